// Lookup into the generated registry of embedded kernels.
#include "runtime/shaders.h"

#include <string>

#include "runtime/error.h"

namespace flexvo::shaders {

struct Entry {
  std::string_view name;
  std::span<const uint32_t> words;
};
extern const Entry kEntries[];
extern const std::size_t kEntryCount;

std::span<const uint32_t> spirv(std::string_view name) {
  for (std::size_t i = 0; i < kEntryCount; ++i)
    if (kEntries[i].name == name) return kEntries[i].words;
  throw Error("no embedded shader named '" + std::string(name) + "'");
}

std::vector<std::string_view> names() {
  std::vector<std::string_view> out;
  for (std::size_t i = 0; i < kEntryCount; ++i) out.push_back(kEntries[i].name);
  return out;
}

}  // namespace flexvo::shaders
