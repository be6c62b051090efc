#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// The mapper's intensities as the epipolar search reads them (depth_search.comp): row pairs of
// one camera's pyramid level (0 or 1; one dispatch each). For every pixel one word holds its
// intensity (low 16 bits) and the one below it (high 16 bits; the last row repeats itself), in
// fixed point with 6 fraction bits, so a bilinear sample loads two words instead of four
// floats. Level 0 holds integers (8-bit images) and level 1 multiples of 1/64 (the [1 3 3 1] / 8
// filter in both directions), all below 1024: the words hold them exactly and the search sees
// the same values bit for bit (docs/decisions.md, "Row-pair intensities").
#include "depth_layouts.h"

layout(std430, binding = DEPTH_PACK_INTENSITY) readonly buffer Intensity { float src[]; };
layout(std430, binding = DEPTH_PACK_ROW_PAIRS) writeonly buffer RowPairs { uint dst[]; };
layout(push_constant) uniform Push { DepthPackParams p; };

uint fixed6(float v) { return min(uint(max(v, 0.0) * 64.0 + 0.5), 0xffffu); }

void main() {
  // A column of FLEXVO_PACK_ROWS pixels per invocation: each row is loaded once.
  const uint x = gl_GlobalInvocationID.x, y0 = gl_GlobalInvocationID.y * uint(FLEXVO_PACK_ROWS);
  if (x >= p.width || y0 >= p.height) return;
  uint cur = fixed6(src[p.src_offset + y0 * p.width + x]);
  const uint y1 = min(y0 + uint(FLEXVO_PACK_ROWS), p.height);
  for (uint y = y0; y < y1; ++y) {
    const uint below = y + 1u < p.height ? fixed6(src[p.src_offset + (y + 1u) * p.width + x]) : cur;
    dst[p.dst_offset + y * p.width + x] = cur | (below << 16u);
    cur = below;
  }
}
