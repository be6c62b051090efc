// Two-pass reduction of FLEXVO_REDUCE_WIDTH (29) floats per element: every workgroup sums
// `elems_per_group` consecutive elements with per-invocation Kahan sums, then reduces across the
// workgroup and writes one partial. Run once over the data and once over the partials (one
// workgroup). Compiled once per variant (shaders/CMakeLists.txt): shared-memory tree, or
// subgroup arithmetic with FLEXVO_SUBGROUP.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "reduce29.glsl"
layout(std430, binding = REDUCE_SRC) readonly buffer Src { float src[]; };
layout(std430, binding = REDUCE_DST) writeonly buffer Dst { float dst[]; };
layout(push_constant) uniform Push { ReduceParams p; };

void main() {
  const uint begin = gl_WorkGroupID.x * p.elems_per_group;
  const uint end = min(begin + p.elems_per_group, p.count);
  float sum[FLEXVO_REDUCE_WIDTH];
  float comp[FLEXVO_REDUCE_WIDTH];
  for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) { sum[c] = 0.0; comp[c] = 0.0; }
  for (uint e = begin + gl_LocalInvocationIndex; e < end; e += gl_WorkGroupSize.x) {
    const uint base = p.src_offset + e * FLEXVO_REDUCE_WIDTH;
    for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) {
      // Kahan: bounds the error of long per-invocation runs (DSO's block accumulation idea).
      const float y = src[base + c] - comp[c];
      const float t = sum[c] + y;
      comp[c] = (t - sum[c]) - y;
      sum[c] = t;
    }
  }
  reduce29_workgroup(sum);
  if (gl_LocalInvocationIndex == 0) {
    const uint out_base = p.dst_offset + gl_WorkGroupID.x * FLEXVO_REDUCE_WIDTH;
    for (int c = 0; c < FLEXVO_REDUCE_WIDTH; ++c) dst[out_base + c] = sum[c];
  }
}
