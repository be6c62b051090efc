// Command recording, submission and GPU timestamps.
#include "runtime/stream.h"

#include <cmath>
#include <limits>

#include "runtime/error.h"

namespace flexvo::vk {
namespace {
constexpr uint32_t kSetsPerPool = 256;

// The buffers of one dispatch in binding order, after checking them against the kernel.
std::vector<const Buffer*> buffers_by_binding(const Kernel& kernel,
                                              std::initializer_list<Binding> buffers,
                                              uint32_t push_bytes) {
  const KernelSpec& spec = kernel.spec();
  if (!kernel) throw Error("Stream::dispatch: the kernel was not created");
  const auto error = [&](uint32_t binding, const std::string& what) {
    return Error("kernel " + spec.name + ": binding " + std::to_string(binding) + " " + what);
  };
  if (push_bytes != spec.push_constant_bytes)
    throw Error("kernel " + spec.name + ": dispatched with " + std::to_string(push_bytes) +
                " push-constant bytes, the kernel takes " +
                std::to_string(spec.push_constant_bytes));
  std::vector<const Buffer*> out(spec.num_buffers, nullptr);
  for (const Binding& b : buffers) {
    if (b.index >= spec.num_buffers) {
      const std::string has = spec.num_buffers
                                  ? "bindings 0.." + std::to_string(spec.num_buffers - 1)
                                  : std::string("none");
      throw error(b.index, "given, the kernel has " + has);
    }
    if (!b.buffer || !*b.buffer) throw error(b.index, "given no buffer");
    if (out[b.index]) throw error(b.index, "given twice");
    out[b.index] = b.buffer;
  }
  for (uint32_t i = 0; i < out.size(); ++i)
    if (!out[i]) throw error(i, "not given");
  return out;
}

}  // namespace

Stream::Stream(Context& ctx, uint32_t max_timestamps) : ctx_(ctx), max_timestamps_(max_timestamps) {
  VkCommandBufferAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  ai.commandPool = ctx.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(ctx.device(), &ai, &cb_), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fci{};
  fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  check(vkCreateFence(ctx.device(), &fci, nullptr, &fence_), "vkCreateFence");
  if (ctx.info().timestamp_valid_bits > 0 && max_timestamps > 0) {
    VkQueryPoolCreateInfo qci{};
    qci.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = max_timestamps;
    check(vkCreateQueryPool(ctx.device(), &qci, nullptr, &queries_), "vkCreateQueryPool");
  }
}

Stream::~Stream() {
  VkDevice d = ctx_.device();
  if (recording_) vkEndCommandBuffer(cb_);
  for (auto p : pools_) vkDestroyDescriptorPool(d, p, nullptr);
  if (queries_) vkDestroyQueryPool(d, queries_, nullptr);
  vkDestroyFence(d, fence_, nullptr);
  vkFreeCommandBuffers(d, ctx_.command_pool(), 1, &cb_);
}

void Stream::begin_if_needed() {
  if (recording_) return;
  VkCommandBufferBeginInfo bi{};
  bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cb_, &bi), "vkBeginCommandBuffer");
  if (queries_) vkCmdResetQueryPool(cb_, queries_, 0, max_timestamps_);
  recording_ = true;
  need_barrier_ = false;
  dispatches_ = 0;
  next_query_ = 0;
  stage_names_.clear();
  stage_queries_.clear();
  open_stages_.clear();
}

void Stream::barrier() {
  VkMemoryBarrier mb{};
  mb.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                     VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
                     VK_ACCESS_INDIRECT_COMMAND_READ_BIT;
  vkCmdPipelineBarrier(cb_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT |
                           VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                       0, 1, &mb, 0, nullptr, 0, nullptr);
}

VkDescriptorSet Stream::allocate_set(VkDescriptorSetLayout layout) {
  for (;;) {
    if (pool_index_ == pools_.size()) {
      VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * 8};
      VkDescriptorPoolCreateInfo ci{};
      ci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
      ci.maxSets = kSetsPerPool;
      ci.poolSizeCount = 1;
      ci.pPoolSizes = &size;
      VkDescriptorPool pool;
      check(vkCreateDescriptorPool(ctx_.device(), &ci, nullptr, &pool), "vkCreateDescriptorPool");
      pools_.push_back(pool);
    }
    VkDescriptorSetAllocateInfo ai{};
    ai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    ai.descriptorPool = pools_[pool_index_];
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout;
    VkDescriptorSet set;
    VkResult r = vkAllocateDescriptorSets(ctx_.device(), &ai, &set);
    if (r == VK_SUCCESS) return set;
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL)
      check(r, "vkAllocateDescriptorSets");
    ++pool_index_;
  }
}

void Stream::bind(const Kernel& kernel, const std::vector<const Buffer*>& bound, const void* push,
                  uint32_t push_bytes) {
  VkDescriptorSet set = allocate_set(kernel.set_layout());
  std::vector<VkDescriptorBufferInfo> infos;
  infos.reserve(bound.size());
  for (const Buffer* b : bound) infos.push_back({b->handle(), 0, VK_WHOLE_SIZE});
  std::vector<VkWriteDescriptorSet> writes(bound.size());
  for (uint32_t i = 0; i < writes.size(); ++i) {
    writes[i] = {};
    writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[i].dstSet = set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  vkUpdateDescriptorSets(ctx_.device(), static_cast<uint32_t>(writes.size()), writes.data(), 0,
                         nullptr);
  vkCmdBindPipeline(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.pipeline());
  vkCmdBindDescriptorSets(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.layout(), 0, 1, &set, 0,
                          nullptr);
  if (push_bytes)
    vkCmdPushConstants(cb_, kernel.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
}

void Stream::record_dispatch(const Kernel& kernel, std::initializer_list<Binding> buffers,
                             const void* push, uint32_t push_bytes,
                             std::array<uint32_t, 3> groups, bool barrier_before) {
  const std::vector<const Buffer*> bound = buffers_by_binding(kernel, buffers, push_bytes);
  begin_if_needed();
  if (need_barrier_ && barrier_before) barrier();
  bind(kernel, bound, push, push_bytes);
  vkCmdDispatch(cb_, groups[0], groups[1], groups[2]);
  need_barrier_ = true;
  ++dispatches_;
}

void Stream::record_dispatch_indirect(const Kernel& kernel, std::initializer_list<Binding> buffers,
                                      const void* push, uint32_t push_bytes, const Buffer& sizes,
                                      size_t offset, bool barrier_before) {
  const std::vector<const Buffer*> bound = buffers_by_binding(kernel, buffers, push_bytes);
  if (!sizes) throw Error("kernel " + kernel.spec().name + ": indirect dispatch given no buffer");
  if (offset % 4 != 0 || offset + 3 * sizeof(uint32_t) > sizes.size())
    throw Error("kernel " + kernel.spec().name + ": indirect dispatch sizes at byte " +
                std::to_string(offset) + " of a " + std::to_string(sizes.size()) +
                "-byte buffer");
  begin_if_needed();
  if (need_barrier_ && barrier_before) barrier();
  bind(kernel, bound, push, push_bytes);
  vkCmdDispatchIndirect(cb_, sizes.handle(), offset);
  need_barrier_ = true;
  ++dispatches_;
}

void Stream::update(Buffer& dst, const void* data, size_t bytes, size_t offset) {
  if (bytes == 0 || bytes % 4 != 0 || bytes > 65536 || offset % 4 != 0 ||
      offset + bytes > dst.size())
    throw Error("Stream::update: " + std::to_string(bytes) + " bytes at byte " +
                std::to_string(offset) + " of a " + std::to_string(dst.size()) +
                "-byte buffer (a multiple of 4, at most 65536, inside the buffer)");
  begin_if_needed();
  if (need_barrier_) barrier();
  vkCmdUpdateBuffer(cb_, dst.handle(), offset, bytes, data);
  need_barrier_ = true;
}

void Stream::copy(const Buffer& src, Buffer& dst, size_t bytes, size_t src_offset,
                  size_t dst_offset) {
  begin_if_needed();
  if (need_barrier_) barrier();
  VkBufferCopy region{src_offset, dst_offset, bytes};
  vkCmdCopyBuffer(cb_, src.handle(), dst.handle(), 1, &region);
  need_barrier_ = true;
}

void Stream::fill(Buffer& dst, uint32_t value, size_t bytes, size_t offset) {
  begin_if_needed();
  if (need_barrier_) barrier();
  vkCmdFillBuffer(cb_, dst.handle(), offset, bytes, value);
  need_barrier_ = true;
}

void Stream::begin_stage(const std::string& name) {
  begin_if_needed();
  stage_names_.push_back(name);
  stage_queries_.push_back({UINT32_MAX, UINT32_MAX});
  open_stages_.push_back(static_cast<uint32_t>(stage_names_.size() - 1));
  if (queries_ && next_query_ < max_timestamps_) {
    if (need_barrier_) barrier();  // the stage starts after earlier work is done
    stage_queries_.back()[0] = next_query_;
    vkCmdWriteTimestamp(cb_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, next_query_++);
  }
}

void Stream::end_stage() {
  if (open_stages_.empty()) throw Error("Stream::end_stage: no stage is open");
  const uint32_t s = open_stages_.back();
  open_stages_.pop_back();
  if (queries_ && next_query_ < max_timestamps_ && stage_queries_[s][0] != UINT32_MAX) {
    stage_queries_[s][1] = next_query_;
    vkCmdWriteTimestamp(cb_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, next_query_++);
  }
}

void Stream::submit_and_wait() {
  times_.clear();
  if (!recording_) return;
  if (!open_stages_.empty())
    throw Error("Stream::submit_and_wait: stage '" + stage_names_[open_stages_.back()] +
                "' is still open");
  check(vkEndCommandBuffer(cb_), "vkEndCommandBuffer");
  recording_ = false;
  VkSubmitInfo si{};
  si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb_;
  check(vkResetFences(ctx_.device(), 1, &fence_), "vkResetFences");
  check(vkQueueSubmit(ctx_.queue(), 1, &si, fence_), "vkQueueSubmit");
  check(vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  for (size_t i = 0; i <= pool_index_ && i < pools_.size(); ++i)
    vkResetDescriptorPool(ctx_.device(), pools_[i], 0);
  pool_index_ = 0;

  std::vector<uint64_t> stamps(next_query_, 0);
  if (queries_ && next_query_ > 0)
    check(vkGetQueryPoolResults(ctx_.device(), queries_, 0, next_query_,
                                stamps.size() * sizeof(uint64_t), stamps.data(), sizeof(uint64_t),
                                VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
          "vkGetQueryPoolResults");
  const uint32_t bits = ctx_.info().timestamp_valid_bits;
  const uint64_t mask = bits >= 64 ? ~uint64_t(0) : ((uint64_t(1) << bits) - 1);
  const double period = ctx_.info().timestamp_period_ns;
  for (size_t s = 0; s < stage_names_.size(); ++s) {
    StageTime t{stage_names_[s], std::numeric_limits<double>::quiet_NaN()};
    const auto q = stage_queries_[s];
    if (q[0] != UINT32_MAX && q[1] != UINT32_MAX) {
      const uint64_t a = stamps[q[0]] & mask, b = stamps[q[1]] & mask;
      const uint64_t ticks = (b - a) & mask;  // wrap-around safe within the valid bits
      t.gpu_ms = static_cast<double>(ticks) * period * 1e-6;
    }
    times_.push_back(t);
  }
}

}  // namespace flexvo::vk
