// Shared by the libFuzzer targets: the input as a file (most parsers read paths), and the rule
// every target checks: bad input may only ever throw flexvo::Error. Any other exception
// escapes and libFuzzer reports it as a crash, as it does ASan/UBSan findings.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "runtime/error.h"

namespace flexvo::fuzz {

// A scratch folder of this process, made once.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("flexvo_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::filesystem::path as_file(std::string_view bytes, const std::string& name) {
  const auto p = scratch() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  return p;
}

template <typename F>
void expect_only_flexvo_errors(F&& f) {
  try {
    f();
  } catch (const Error&) {
    // The one way to refuse input.
  }
}

}  // namespace flexvo::fuzz
