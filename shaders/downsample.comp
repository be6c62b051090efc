// 2x downsampling: separable [1 3 3 1]/8 centred at fine coordinate 2x + 0.5, which keeps the
// pixel-centre convention c_l = (c_0 + 0.5) / 2^l - 0.5; borders are clamped.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
layout(std430, binding = IMAGE_OP_SRC) readonly buffer Src { float src[]; };
layout(std430, binding = IMAGE_OP_DST) writeonly buffer Dst { float dst[]; };
layout(push_constant) uniform Push { DownsampleParams p; };

const float kW[4] = float[4](0.125, 0.375, 0.375, 0.125);

void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y;
  if (x >= p.dst_width || y >= p.dst_height) return;
  const int w = int(p.src_width), h = int(p.src_height);
  float acc = 0.0;
  for (int j = 0; j < 4; ++j) {
    const int sy = clamp(int(2 * y) - 1 + j, 0, h - 1);
    float row = 0.0;
    for (int i = 0; i < 4; ++i) {
      const int sx = clamp(int(2 * x) - 1 + i, 0, w - 1);
      row += kW[i] * src[p.src_offset + uint(sy * w + sx)];
    }
    acc += kW[j] * row;
  }
  dst[p.dst_offset + y * p.dst_width + x] = acc;
}
