// What a compiled kernel declares to the host, read from its SPIR-V: the storage-buffer
// bindings of set 0 and the size of its push-constant block. vk::Kernel checks a KernelSpec
// against it, so a host that disagrees with the shader gets a flexvo::Error, not a wrong result.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace flexvo::vk {

struct ShaderInterface {
  std::vector<uint32_t> bindings;    // binding numbers of set 0, ascending
  uint32_t push_constant_bytes = 0;  // 0: no push-constant block
};

// Throws flexvo::Error naming `name` when the module is malformed, uses a descriptor set other
// than 0, or holds a push-constant member type this reader does not size.
ShaderInterface shader_interface(const std::string& name, std::span<const uint32_t> words);

}  // namespace flexvo::vk
