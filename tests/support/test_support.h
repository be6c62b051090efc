// Shared test helpers: one Vulkan context per test binary (validation on when the layer is
// installed; any message fails the running test), paths to ../shared/data, temp folders.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <string>

#include "runtime/context.h"
#include "runtime/error.h"

namespace flexvo::test {

// The test binary's context. Created on first use with validation enabled when
// VK_LAYER_KHRONOS_validation is installed (FLEXVO_VALIDATION=0 turns it off).
vk::Context& context();

// ../shared/data/<name> beside the checkout (or $FLEXVO_DATA_DIR/<name>). Empty path when
// missing: the caller skips with a notice, except under CI=true where the test fails.
std::filesystem::path data_dir(const std::string& name);

// A fresh, empty folder under the build tree, removed at the start of the next run.
std::filesystem::path temp_dir(const std::string& name);

// Path of a program built by this project (e.g. the flexvo CLI), from the FLEXVO_CLI define.
std::filesystem::path cli_path();

// The message of the flexvo::Error that f throws, or "(no error)": for exact-message tests.
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Runs a shell command, returns its exit status; stdout+stderr go to `output`.
int run_command(const std::string& command, std::string* output);

}  // namespace flexvo::test

// Use in a test body: skips (or fails under CI) when the data folder is missing.
#define FLEXVO_REQUIRE_DATA(var, name)                                                   \
  const std::filesystem::path var = ::flexvo::test::data_dir(name);                      \
  if (var.empty()) {                                                                     \
    if (std::getenv("CI") && std::string(std::getenv("CI")) == "true")                   \
      FAIL() << "shared data folder " << name << " is missing (expected ../shared/data/" \
             << name << ")";                                                             \
    GTEST_SKIP() << "shared data folder " << name << " not found: skipping";             \
  }
