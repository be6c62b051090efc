// Pass 2 of the tracker's reduction: workgroup `pair` sums that pair's per-workgroup partials
// (Kahan per invocation, then the fixed tree of track_reduce.glsl) into TRACK_WIDTH floats at
// out[pair * TRACK_WIDTH]; the host finishes in double. Compiled once per variant
// (shaders/CMakeLists.txt): TRACK_WIDTH = TRACK_WIDTH_POSE or TRACK_WIDTH_BRIGHT, and
// FLEXVO_SUBGROUP for the subgroup reduction.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "track_layouts.h"
#ifndef TRACK_WIDTH
#error "TRACK_WIDTH is set per variant by flexvo_shader() (shaders/CMakeLists.txt)"
#endif
#include "track_reduce.glsl"
layout(std430, binding = TRACK_REDUCE_PAIRS) readonly buffer Pairs { TrackPair pairs[]; };
layout(std430, binding = TRACK_REDUCE_PARTIALS) readonly buffer Partials { float partials[]; };
layout(std430, binding = TRACK_REDUCE_SUMS) writeonly buffer Sums { float sums[]; };
layout(push_constant) uniform Push { TrackReduceParams p; };

void main() {
  const uint pair_index = gl_WorkGroupID.x;
  if (pair_index >= p.num_pairs) return;
  const TrackPair pr = pairs[pair_index];
  const uint groups = (pr.point_count + p.points_per_group - 1) / p.points_per_group;
  float sum[TRACK_WIDTH];
  float comp[TRACK_WIDTH];
  for (int c = 0; c < TRACK_WIDTH; ++c) { sum[c] = 0.0; comp[c] = 0.0; }
  for (uint e = gl_LocalInvocationIndex; e < groups; e += gl_WorkGroupSize.x) {
    const uint base = (pr.partial_offset + e) * TRACK_WIDTH;
    for (int c = 0; c < TRACK_WIDTH; ++c) {
      const float y = partials[base + c] - comp[c];
      const float s = sum[c] + y;
      comp[c] = (s - sum[c]) - y;
      sum[c] = s;
    }
  }
  track_reduce_workgroup(sum);
  if (gl_LocalInvocationIndex == 0)
    for (int c = 0; c < TRACK_WIDTH; ++c) sums[pair_index * TRACK_WIDTH + c] = sum[c];
}
