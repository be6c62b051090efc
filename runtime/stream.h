// Records many dispatches (with the barriers between them) into one command buffer, submits
// once and waits on a fence. GPU timestamps per named stage. Reusable: after wait() the stream
// can record again. Not thread-safe; one stream per thread.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/kernel.h"

namespace flexvo::vk {

// One storage buffer at a binding index named in the kernel's layouts header
// (e.g. {DEPTH_FUSE_STATES, &states}).
struct Binding {
  uint32_t index;
  const Buffer* buffer;
};

struct StageTime {
  std::string name;
  double gpu_ms = 0;  // NaN when the queue has no timestamps
};

class Stream {
 public:
  explicit Stream(Context& ctx, uint32_t max_timestamps = 256);
  ~Stream();
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  // Records a dispatch. Every binding of the kernel is given exactly once, by index, and the
  // push constants have the kernel's size; otherwise a flexvo::Error (always checked) and
  // nothing is recorded. A compute->compute memory barrier is recorded before every dispatch
  // after the first, so consecutive dispatches see each other's writes; use
  // dispatch_concurrent() for independent dispatches that may overlap.
  void dispatch(const Kernel& kernel, std::initializer_list<Binding> buffers, const void* push,
                uint32_t push_bytes, std::array<uint32_t, 3> groups) {
    record_dispatch(kernel, buffers, push, push_bytes, groups, true);
  }
  template <class Push>
  void dispatch(const Kernel& kernel, std::initializer_list<Binding> buffers, const Push& push,
                std::array<uint32_t, 3> groups) {
    record_dispatch(kernel, buffers, &push, sizeof(Push), groups, true);
  }
  // Same, without the barrier before it (caller guarantees independence from the previous one).
  template <class Push>
  void dispatch_concurrent(const Kernel& kernel, std::initializer_list<Binding> buffers,
                           const Push& push, std::array<uint32_t, 3> groups) {
    record_dispatch(kernel, buffers, &push, sizeof(Push), groups, false);
  }
  // Records a dispatch whose workgroup counts (three uint32: x, y, z) are read from `sizes` at
  // `offset` (a multiple of 4) when it runs, so an earlier kernel of the same submission can
  // size it; the barrier before it makes that kernel's writes visible to the read. Every
  // count must be within the device's maxComputeWorkGroupCount (the caller's contract).
  template <class Push>
  void dispatch_indirect(const Kernel& kernel, std::initializer_list<Binding> buffers,
                         const Push& push, const Buffer& sizes, size_t offset) {
    record_dispatch_indirect(kernel, buffers, &push, sizeof(Push), sizes, offset, true);
  }
  // Same, without the barrier before it (independent of the previous dispatch, whose sizes were
  // made visible by an earlier barrier).
  template <class Push>
  void dispatch_indirect_concurrent(const Kernel& kernel, std::initializer_list<Binding> buffers,
                                    const Push& push, const Buffer& sizes, size_t offset) {
    record_dispatch_indirect(kernel, buffers, &push, sizeof(Push), sizes, offset, false);
  }
  // Writes `bytes` (a multiple of 4, at most 65536) of host data into dst when the commands
  // run, in order with the other commands (vkCmdUpdateBuffer): for small per-submission
  // records that a host upload would race with.
  void update(Buffer& dst, const void* data, size_t bytes, size_t offset = 0);
  void copy(const Buffer& src, Buffer& dst, size_t bytes, size_t src_offset = 0,
            size_t dst_offset = 0);
  void fill(Buffer& dst, uint32_t value, size_t bytes = VK_WHOLE_SIZE, size_t offset = 0);

  // Timestamps around a named stage: begin_stage(name) ... end_stage().
  void begin_stage(const std::string& name);
  void end_stage();

  // Submits what was recorded and waits on the fence. Returns the stages' GPU times.
  void submit_and_wait();
  const std::vector<StageTime>& stage_times() const { return times_; }
  uint32_t dispatch_count() const { return dispatches_; }

 private:
  void record_dispatch(const Kernel& kernel, std::initializer_list<Binding> buffers,
                       const void* push, uint32_t push_bytes, std::array<uint32_t, 3> groups,
                       bool barrier_before);
  void record_dispatch_indirect(const Kernel& kernel, std::initializer_list<Binding> buffers,
                                const void* push, uint32_t push_bytes, const Buffer& sizes,
                                size_t offset, bool barrier_before);
  // Binds the kernel, a fresh descriptor set with the buffers and the push constants.
  void bind(const Kernel& kernel, const std::vector<const Buffer*>& bound, const void* push,
            uint32_t push_bytes);
  void begin_if_needed();
  void barrier();
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout);

  Context& ctx_;
  VkCommandBuffer cb_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  uint32_t max_timestamps_;
  std::vector<VkDescriptorPool> pools_;
  size_t pool_index_ = 0;
  bool recording_ = false;
  bool need_barrier_ = false;
  uint32_t dispatches_ = 0;
  uint32_t next_query_ = 0;
  std::vector<std::string> stage_names_;
  std::vector<uint32_t> open_stages_;
  std::vector<std::array<uint32_t, 2>> stage_queries_;
  std::vector<StageTime> times_;
};

}  // namespace flexvo::vk
