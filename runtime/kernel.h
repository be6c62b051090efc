// A compute pipeline from embedded SPIR-V. Convention for every kernel: set 0 holds
// `num_buffers` storage buffers at bindings 0..n-1 (std430), their indices and count named in
// the kernel's layouts header (shaders/include/*layouts.h); one push-constant struct from the
// same header; the workgroup size comes from specialization constants 0, 1, 2
// (`layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;`), further
// specialization constants (ids 3...) are 32-bit values given in `constants`. The constructor
// checks num_buffers and push_constant_bytes against the SPIR-V (always, a flexvo::Error).
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/context.h"

namespace flexvo::vk {

struct KernelSpec {
  std::string name;              // embedded shader name (file name without .comp)
  uint32_t num_buffers = 1;
  uint32_t push_constant_bytes = 0;
  std::array<uint32_t, 3> local_size = {64, 1, 1};
  std::vector<uint32_t> constants;  // specialization constants 3, 4, ...
};

class Kernel {
 public:
  Kernel() = default;
  Kernel(Context& ctx, const KernelSpec& spec);
  ~Kernel();
  Kernel(Kernel&& other) noexcept;
  Kernel& operator=(Kernel&& other) noexcept;
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  const KernelSpec& spec() const { return spec_; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  explicit operator bool() const { return pipeline_ != VK_NULL_HANDLE; }

  // Workgroups needed to cover `n` invocations along each axis.
  std::array<uint32_t, 3> groups_for(uint32_t nx, uint32_t ny = 1, uint32_t nz = 1) const;

 private:
  void release();

  Context* ctx_ = nullptr;
  KernelSpec spec_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

}  // namespace flexvo::vk
