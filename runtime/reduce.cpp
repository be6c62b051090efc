// Two-pass reduction driver.
#include "runtime/reduce.h"

#include <algorithm>

#include "runtime/error.h"

namespace flexvo::vk {

Reducer::Reducer(Context& ctx, ReduceVariant variant, uint32_t workgroup)
    : ctx_(ctx), workgroup_(workgroup) {
  if (workgroup == 0 || (workgroup & (workgroup - 1)) != 0)
    throw Error("reduction workgroup size must be a power of two, got " + std::to_string(workgroup));
  if (variant == ReduceVariant::kAuto)
    variant = ctx.info().subgroup_arithmetic && ctx.info().subgroup_size > 0
                  ? ReduceVariant::kSubgroup
                  : ReduceVariant::kShared;
  // The subgroup variant keeps one partial per subgroup in shared memory (<= 128 of them).
  if (variant == ReduceVariant::kSubgroup && ctx.info().subgroup_size > 0 &&
      workgroup / ctx.info().subgroup_size > 128)
    variant = ReduceVariant::kShared;
  variant_ = variant;
  KernelSpec spec;
  spec.name = variant == ReduceVariant::kSubgroup ? "reduce29_subgroup" : "reduce29_shared";
  spec.num_buffers = REDUCE_BINDINGS;
  spec.push_constant_bytes = sizeof(gpu::ReduceParams);
  spec.local_size = {workgroup, 1, 1};
  kernel_ = Kernel(ctx, spec);
  reserve_slots(1);
}

void Reducer::reserve_slots(uint32_t slots) {
  if (slots <= slots_) return;
  slots_ = slots;
  partials_ = Buffer(ctx_, size_t(slots) * kMaxGroups * kReduceWidth * sizeof(float));
  result_ = Buffer(ctx_, kReduceWidth * sizeof(float));
}

void Reducer::record(Stream& stream, const Buffer& src, uint32_t count, uint32_t src_offset,
                     Buffer& dst, uint32_t dst_offset, uint32_t scratch_slot) {
  if (scratch_slot >= slots_)
    throw Error("Reducer::record: scratch slot " + std::to_string(scratch_slot) + " of " +
                std::to_string(slots_) + " reserved");
  // Each group covers at least one element per invocation; at most kMaxGroups groups.
  uint32_t per_group = std::max<uint32_t>(workgroup_, (count + kMaxGroups - 1) / kMaxGroups);
  uint32_t groups = std::max<uint32_t>(1, (count + per_group - 1) / per_group);
  const uint32_t scratch = scratch_slot * kMaxGroups * kReduceWidth;
  gpu::ReduceParams p1{count, per_group, src_offset, scratch};
  stream.dispatch(kernel_, {{REDUCE_SRC, &src}, {REDUCE_DST, &partials_}}, p1, {groups, 1, 1});
  gpu::ReduceParams p2{groups, groups, scratch, dst_offset};
  stream.dispatch(kernel_, {{REDUCE_SRC, &partials_}, {REDUCE_DST, &dst}}, p2, {1, 1, 1});
}

std::array<double, kReduceWidth> Reducer::sum(Stream& stream, const Buffer& src, uint32_t count) {
  record(stream, src, count, 0, result_, 0);
  stream.submit_and_wait();
  std::array<float, kReduceWidth> f{};
  result_.download(f.data(), sizeof(f));
  std::array<double, kReduceWidth> out{};
  for (uint32_t i = 0; i < kReduceWidth; ++i) out[i] = f[i];
  return out;
}

}  // namespace flexvo::vk
