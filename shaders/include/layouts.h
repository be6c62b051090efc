// Push-constant layouts, binding indices and the packed pose shared by GLSL and C++. Only
// 32-bit scalars, so std430 and the C++ struct layout agree without padding; the C++ side
// checks sizes with static_assert, vk::Kernel checks bindings and push size against the SPIR-V.
#ifndef FLEXVO_LAYOUTS_H
#define FLEXVO_LAYOUTS_H

#ifdef __cplusplus
#include <cstdint>
namespace flexvo::gpu {
using uint = std::uint32_t;
#endif

// A rigid transform a_from_b as the kernels read it (float): rotation row-major, then
// translation. Packed by pack_pose() (vo/packed_pose.h), unpacked by pose_rotation() and
// pose_translation() (shaders/include/common.glsl).
struct PackedPose {
  float r00, r01, r02, r10, r11, r12, r20, r21, r22;
  float t0, t1, t2;
};

// Binding indices of every kernel's storage buffers (set 0), named in the GLSL declarations
// and in the host's dispatch calls; <KERNEL>_BINDINGS counts them (bindings 0..count-1).
// u8_to_float.comp, downsample.comp, gradients.comp:
#define IMAGE_OP_SRC 0
#define IMAGE_OP_DST 1
#define IMAGE_OP_BINDINGS 2
// reduce29.comp:
#define REDUCE_SRC 0
#define REDUCE_DST 1
#define REDUCE_BINDINGS 2

// u8_to_float.comp: 8-bit image (4 pixels per uint, row stride in bytes) to float.
struct ConvertParams {
  uint width;
  uint height;
  uint src_stride_bytes;
  uint src_offset_bytes;
};

// downsample.comp: 2x downsampling with the [1 3 3 1]/8 binomial kernel in x and y, centred
// at the coarse pixel's centre (2x + 0.5 in fine pixels), borders clamped.
struct DownsampleParams {
  uint src_width;
  uint src_height;
  uint dst_width;
  uint dst_height;
  uint src_offset;  // in floats
  uint dst_offset;  // in floats
};

// gradients.comp: central differences, one-sided at the borders; output interleaved (gx, gy).
struct GradientParams {
  uint width;
  uint height;
  uint src_offset;  // in floats
  uint dst_offset;  // in vec2
};

// reduce29_*.comp: sums kReduceWidth floats per element.
struct ReduceParams {
  uint count;           // elements in the input
  uint elems_per_group; // elements each workgroup of pass 1 covers
  uint src_offset;      // in floats
  uint dst_offset;      // in floats
};

#define FLEXVO_REDUCE_WIDTH 29

#ifdef __cplusplus
}  // namespace flexvo::gpu
#endif
#endif
