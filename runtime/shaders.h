// Embedded SPIR-V of every shaders/*.comp, compiled and validated at build time.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace flexvo::shaders {

// Words of the named kernel (file name without .comp); throws flexvo::Error if unknown.
std::span<const uint32_t> spirv(std::string_view name);
std::vector<std::string_view> names();

}  // namespace flexvo::shaders
