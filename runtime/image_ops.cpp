// Pyramid construction on the device.
#include "runtime/image_ops.h"

#include <algorithm>
#include <cstring>

namespace flexvo::vk {
namespace {
KernelSpec spec2d(const char* name, uint32_t push) {
  KernelSpec s;
  s.name = name;
  s.num_buffers = IMAGE_OP_BINDINGS;
  s.push_constant_bytes = push;
  s.local_size = {16, 8, 1};
  return s;
}
}  // namespace

std::vector<LevelSize> pyramid_sizes(uint32_t width, uint32_t height, uint32_t levels) {
  std::vector<LevelSize> out;
  LevelSize s{width, height};
  for (uint32_t l = 0; l < levels; ++l) {
    out.push_back(s);
    s = {std::max(1u, s.width / 2), std::max(1u, s.height / 2)};
  }
  return out;
}

ImageOps::ImageOps(Context& ctx)
    : ctx_(ctx),
      convert_(ctx, spec2d("u8_to_float", sizeof(gpu::ConvertParams))),
      downsample_(ctx, spec2d("downsample", sizeof(gpu::DownsampleParams))),
      gradients_(ctx, spec2d("gradients", sizeof(gpu::GradientParams))) {}

GpuPyramid ImageOps::make_pyramid(uint32_t width, uint32_t height, uint32_t levels) const {
  GpuPyramid p;
  p.sizes = pyramid_sizes(width, height, levels);
  uint32_t total = 0;
  for (const auto& s : p.sizes) {
    p.offsets.push_back(total);
    total += s.width * s.height;
  }
  p.intensity = Buffer(ctx_, size_t(total) * sizeof(float));
  p.gradient = Buffer(ctx_, size_t(total) * 2 * sizeof(float));
  p.raw_stride = (width + 3) & ~3u;
  p.raw = Buffer(ctx_, size_t(p.raw_stride) * height);
  return p;
}

void ImageOps::upload_u8(GpuPyramid& pyr, const uint8_t* pixels, uint32_t stride) const {
  const auto& s = pyr.sizes[0];
  if (stride == pyr.raw_stride) {
    pyr.raw.upload(pixels, size_t(stride) * s.height);
    return;
  }
  std::vector<uint8_t> packed(size_t(pyr.raw_stride) * s.height, 0);
  for (uint32_t y = 0; y < s.height; ++y)
    std::memcpy(&packed[size_t(y) * pyr.raw_stride], pixels + size_t(y) * stride, s.width);
  pyr.raw.upload(packed.data(), packed.size());
}

void ImageOps::record_convert(Stream& s, const Buffer& src, const gpu::ConvertParams& p,
                              Buffer& dst) const {
  s.dispatch(convert_, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, p,
             convert_.groups_for(p.width, p.height));
}

void ImageOps::record_downsample(Stream& s, const Buffer& src, Buffer& dst,
                                 const gpu::DownsampleParams& p) const {
  s.dispatch(downsample_, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, p,
             downsample_.groups_for(p.dst_width, p.dst_height));
}

void ImageOps::record_gradients(Stream& s, const Buffer& src, Buffer& dst,
                                const gpu::GradientParams& p) const {
  s.dispatch(gradients_, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, p,
             gradients_.groups_for(p.width, p.height));
}

void ImageOps::record_build(Stream& stream, GpuPyramid& pyr) const {
  const auto& s0 = pyr.sizes[0];
  record_convert(stream, pyr.raw, {s0.width, s0.height, pyr.raw_stride, 0}, pyr.intensity);
  for (size_t l = 1; l < pyr.sizes.size(); ++l) {
    const auto& a = pyr.sizes[l - 1];
    const auto& b = pyr.sizes[l];
    record_downsample(stream, pyr.intensity, pyr.intensity,
                      {a.width, a.height, b.width, b.height, pyr.offsets[l - 1], pyr.offsets[l]});
  }
  for (size_t l = 0; l < pyr.sizes.size(); ++l) {
    const auto& a = pyr.sizes[l];
    record_gradients(stream, pyr.intensity, pyr.gradient,
                     {a.width, a.height, pyr.offsets[l], pyr.offsets[l]});
  }
}

}  // namespace flexvo::vk
