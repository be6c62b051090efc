// Deterministic two-pass reduction of FLEXVO_REDUCE_WIDTH (29) floats per element: the shape
// of the tracker's normal equations (21 upper-triangle H + 6 g + sum W r^2 + count). Pass 1:
// per-workgroup partials; pass 2: one workgroup over the partials; the host reads 29 floats
// and continues in double. Subgroup or shared-memory variant chosen from device features.
#pragma once

#include <array>
#include <cstdint>

#include "layouts.h"
#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace flexvo::vk {

inline constexpr uint32_t kReduceWidth = FLEXVO_REDUCE_WIDTH;
static_assert(sizeof(gpu::ReduceParams) == 16, "ReduceParams must match layouts.h");

enum class ReduceVariant { kAuto, kSubgroup, kShared };

class Reducer {
 public:
  static constexpr uint32_t kMaxGroups = 1024;
  Reducer(Context& ctx, ReduceVariant variant = ReduceVariant::kAuto, uint32_t workgroup = 128);

  ReduceVariant variant() const { return variant_; }
  uint32_t workgroup_size() const { return workgroup_; }

  // Records both passes: sums `count` elements of `src` (starting at float `src_offset`) into
  // 29 floats at float offset `dst_offset` of `dst`. Uses the reducer's scratch buffer, so one
  // reducer serves one reduction in flight per submission unless `scratch_slot` differs
  // (slots 0..max_slots-1).
  void record(Stream& stream, const Buffer& src, uint32_t count, uint32_t src_offset,
              Buffer& dst, uint32_t dst_offset, uint32_t scratch_slot = 0);
  // Convenience: record, submit, wait, read back in double.
  std::array<double, kReduceWidth> sum(Stream& stream, const Buffer& src, uint32_t count);

  void reserve_slots(uint32_t slots);

 private:
  Context& ctx_;
  ReduceVariant variant_;
  uint32_t workgroup_;
  Kernel kernel_;
  Buffer partials_;
  Buffer result_;
  uint32_t slots_ = 0;
};

}  // namespace flexvo::vk
