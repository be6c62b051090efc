// Image kernels on float buffers: 8-bit to float, 2x Gaussian downsampling into a pyramid,
// gradients. Images are row-major float buffers (no VkImage): bilinear sampling is done in the
// kernels that need it, which keeps one code path for every driver.
#pragma once

#include <cstdint>
#include <vector>

#include "layouts.h"
#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace flexvo::vk {

static_assert(sizeof(gpu::ConvertParams) == 16);
static_assert(sizeof(gpu::DownsampleParams) == 24);
static_assert(sizeof(gpu::GradientParams) == 16);

struct LevelSize {
  uint32_t width = 0, height = 0;
};

// Level l+1 has floor(w/2) x floor(h/2) pixels (at least 1).
std::vector<LevelSize> pyramid_sizes(uint32_t width, uint32_t height, uint32_t levels);

// A pyramid of one camera on the device: intensities of all levels in one buffer, gradients
// (vec2 per pixel) of all levels in another, with per-level offsets.
struct GpuPyramid {
  std::vector<LevelSize> sizes;
  std::vector<uint32_t> offsets;  // in pixels, the same for both buffers
  Buffer intensity;               // float per pixel
  Buffer gradient;                // vec2 per pixel
  Buffer raw;                     // 8-bit input staging (4 pixels per uint)
  uint32_t raw_stride = 0;        // bytes per input row
};

class ImageOps {
 public:
  explicit ImageOps(Context& ctx);

  GpuPyramid make_pyramid(uint32_t width, uint32_t height, uint32_t levels) const;
  // Uploads 8-bit pixels (rows `stride` bytes apart) into pyr.raw.
  void upload_u8(GpuPyramid& pyr, const uint8_t* pixels, uint32_t stride) const;
  // Records conversion, every downsampling and every gradient kernel.
  void record_build(Stream& stream, GpuPyramid& pyr) const;

  // Building blocks (also used by the parity tests).
  void record_convert(Stream& s, const Buffer& src, const gpu::ConvertParams& p, Buffer& dst) const;
  void record_downsample(Stream& s, const Buffer& src, Buffer& dst,
                         const gpu::DownsampleParams& p) const;
  void record_gradients(Stream& s, const Buffer& src, Buffer& dst,
                        const gpu::GradientParams& p) const;

 private:
  Context& ctx_;
  Kernel convert_, downsample_, gradients_;
};

}  // namespace flexvo::vk
