// Compute pipelines from embedded SPIR-V with the project's binding convention.
#include "runtime/kernel.h"

#include <utility>

#include "runtime/error.h"
#include "runtime/shader_interface.h"
#include "runtime/shaders.h"

namespace flexvo::vk {
namespace {

// The host's view of a kernel (spec) against the shader's (its SPIR-V).
void check_interface(const KernelSpec& spec, std::span<const uint32_t> words) {
  const ShaderInterface shader = shader_interface(spec.name, words);
  bool contiguous = true;
  for (size_t i = 0; i < shader.bindings.size(); ++i) contiguous &= shader.bindings[i] == i;
  const std::string declared =
      shader.bindings.empty() ? "no bindings"
      : contiguous ? "bindings 0.." + std::to_string(shader.bindings.size() - 1)
                   : "bindings that are not 0..n-1";
  if (!contiguous || shader.bindings.size() != spec.num_buffers)
    throw Error("kernel " + spec.name + ": the host gives num_buffers = " +
                std::to_string(spec.num_buffers) + ", the shader declares " + declared);
  if (shader.push_constant_bytes != spec.push_constant_bytes)
    throw Error("kernel " + spec.name + ": the host gives push_constant_bytes = " +
                std::to_string(spec.push_constant_bytes) + ", the shader's push constants are " +
                std::to_string(shader.push_constant_bytes) + " bytes");
}

}  // namespace

Kernel::Kernel(Context& ctx, const KernelSpec& spec) : ctx_(&ctx), spec_(spec) {
  const auto words = shaders::spirv(spec.name);
  check_interface(spec, words);
  const uint64_t invocations =
      uint64_t(spec.local_size[0]) * spec.local_size[1] * spec.local_size[2];
  if (invocations == 0 || invocations > ctx.info().max_workgroup_invocations)
    throw Error("kernel " + spec.name + ": workgroup of " + std::to_string(invocations) +
                " invocations exceeds the device limit of " +
                std::to_string(ctx.info().max_workgroup_invocations));
  try {
    VkShaderModuleCreateInfo smci{};
    smci.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
    smci.codeSize = words.size_bytes();
    smci.pCode = words.data();
    check(vkCreateShaderModule(ctx.device(), &smci, nullptr, &module_), "vkCreateShaderModule");

    std::vector<VkDescriptorSetLayoutBinding> bindings(spec.num_buffers);
    for (uint32_t i = 0; i < spec.num_buffers; ++i) {
      bindings[i].binding = i;
      bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      bindings[i].descriptorCount = 1;
      bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    VkDescriptorSetLayoutCreateInfo dslci{};
    dslci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    dslci.bindingCount = spec.num_buffers;
    dslci.pBindings = bindings.data();
    check(vkCreateDescriptorSetLayout(ctx.device(), &dslci, nullptr, &set_layout_),
          "vkCreateDescriptorSetLayout");

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, spec.push_constant_bytes};
    VkPipelineLayoutCreateInfo plci{};
    plci.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    plci.setLayoutCount = 1;
    plci.pSetLayouts = &set_layout_;
    plci.pushConstantRangeCount = spec.push_constant_bytes ? 1 : 0;
    plci.pPushConstantRanges = spec.push_constant_bytes ? &range : nullptr;
    check(vkCreatePipelineLayout(ctx.device(), &plci, nullptr, &layout_), "vkCreatePipelineLayout");

    std::vector<uint32_t> values = {spec.local_size[0], spec.local_size[1], spec.local_size[2]};
    values.insert(values.end(), spec.constants.begin(), spec.constants.end());
    std::vector<VkSpecializationMapEntry> entries(values.size());
    for (uint32_t i = 0; i < values.size(); ++i)
      entries[i] = {i, static_cast<uint32_t>(i * sizeof(uint32_t)), sizeof(uint32_t)};
    VkSpecializationInfo si{};
    si.mapEntryCount = static_cast<uint32_t>(entries.size());
    si.pMapEntries = entries.data();
    si.dataSize = values.size() * sizeof(uint32_t);
    si.pData = values.data();

    VkComputePipelineCreateInfo cpci{};

    cpci.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
    cpci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    cpci.stage.module = module_;
    cpci.stage.pName = "main";
    cpci.stage.pSpecializationInfo = &si;
    cpci.layout = layout_;
    check(vkCreateComputePipelines(ctx.device(), ctx.pipeline_cache(), 1, &cpci, nullptr, &pipeline_),
          ("vkCreateComputePipelines(" + spec.name + ")").c_str());
  } catch (...) {
    release();
    throw;
  }
}

Kernel::~Kernel() { release(); }

Kernel::Kernel(Kernel&& o) noexcept { *this = std::move(o); }

Kernel& Kernel::operator=(Kernel&& o) noexcept {
  if (this != &o) {
    release();
    ctx_ = o.ctx_;
    spec_ = std::move(o.spec_);
    module_ = std::exchange(o.module_, VK_NULL_HANDLE);
    set_layout_ = std::exchange(o.set_layout_, VK_NULL_HANDLE);
    layout_ = std::exchange(o.layout_, VK_NULL_HANDLE);
    pipeline_ = std::exchange(o.pipeline_, VK_NULL_HANDLE);
  }
  return *this;
}

void Kernel::release() {
  if (!ctx_) return;
  VkDevice d = ctx_->device();
  if (pipeline_) vkDestroyPipeline(d, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(d, layout_, nullptr);
  if (set_layout_) vkDestroyDescriptorSetLayout(d, set_layout_, nullptr);
  if (module_) vkDestroyShaderModule(d, module_, nullptr);
  pipeline_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE;
  set_layout_ = VK_NULL_HANDLE;
  module_ = VK_NULL_HANDLE;
}

std::array<uint32_t, 3> Kernel::groups_for(uint32_t nx, uint32_t ny, uint32_t nz) const {
  auto div = [](uint32_t n, uint32_t d) { return n == 0 ? 1u : (n + d - 1) / d; };
  return {div(nx, spec_.local_size[0]), div(ny, spec_.local_size[1]), div(nz, spec_.local_size[2])};
}

}  // namespace flexvo::vk
