// 8-bit image (4 pixels per uint, rows `src_stride_bytes` apart) to float intensities [0,255].
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
layout(std430, binding = IMAGE_OP_SRC) readonly buffer Src { uint src[]; };
layout(std430, binding = IMAGE_OP_DST) writeonly buffer Dst { float dst[]; };
layout(push_constant) uniform Push { ConvertParams p; };

void main() {
  const uint x = gl_GlobalInvocationID.x, y = gl_GlobalInvocationID.y;
  if (x >= p.width || y >= p.height) return;
  const uint byte_index = p.src_offset_bytes + y * p.src_stride_bytes + x;
  const uint word = src[byte_index >> 2];
  dst[y * p.width + x] = float((word >> ((byte_index & 3u) * 8u)) & 0xFFu);
}
