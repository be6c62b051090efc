// Image gradients by central differences (one-sided at the borders, 0 for a 1-pixel axis);
// output interleaved (gx, gy) per pixel.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
layout(std430, binding = IMAGE_OP_SRC) readonly buffer Src { float src[]; };
layout(std430, binding = IMAGE_OP_DST) writeonly buffer Dst { vec2 dst[]; };
layout(push_constant) uniform Push { GradientParams p; };

float at(int x, int y) { return src[p.src_offset + uint(y * int(p.width) + x)]; }

void main() {
  const uint ux = gl_GlobalInvocationID.x, uy = gl_GlobalInvocationID.y;
  if (ux >= p.width || uy >= p.height) return;
  const int x = int(ux), y = int(uy), w = int(p.width), h = int(p.height);
  const int x0 = max(x - 1, 0), x1 = min(x + 1, w - 1);
  const int y0 = max(y - 1, 0), y1 = min(y + 1, h - 1);
  const float gx = x1 > x0 ? (at(x1, y) - at(x0, y)) / float(x1 - x0) : 0.0;
  const float gy = y1 > y0 ? (at(x, y1) - at(x, y0)) / float(y1 - y0) : 0.0;
  dst[p.dst_offset + uy * p.width + ux] = vec2(gx, gy);
}
