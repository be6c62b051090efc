// Parity of the image kernels against the CPU references, on sizes that are not multiples of
// the workgroup size.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "reference/image_reference.h"
#include "runtime/image_ops.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

struct Size {
  int w, h;
};

std::vector<uint8_t> random_u8(int w, int h, int stride, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> px(size_t(stride) * h, 0);
  // Mix of noise and structure (edges, ramps), so clamped borders and gradients both matter.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int v = int(rng() % 256);
      if ((x / 7 + y / 5) % 3 == 0) v = (x * 13 + y * 7) % 256;
      px[size_t(y) * stride + x] = uint8_t(v);
    }
  return px;
}

class ImageKernels : public ::testing::TestWithParam<Size> {};

TEST_P(ImageKernels, PyramidAndGradientsMatchReference) {
  auto& ctx = test::context();
  vk::ImageOps ops(ctx);
  const auto [w, h] = GetParam();
  const int levels = 5;
  const int stride = w + 5;  // a padded input stride, as cv::Mat rows may have
  auto px = random_u8(w, h, stride, 1234u + w * 31 + h);

  auto pyr = ops.make_pyramid(w, h, levels);
  ops.upload_u8(pyr, px.data(), stride);
  vk::Stream stream(ctx);
  ops.record_build(stream, pyr);
  stream.submit_and_wait();

  size_t total = 0;
  for (auto s : pyr.sizes) total += size_t(s.width) * s.height;
  auto gpu_i = pyr.intensity.download_vector<float>(total);
  auto gpu_g = pyr.gradient.download_vector<float>(total * 2);

  auto ref = reference::from_u8(px, w, h, stride);
  for (int l = 0; l < levels; ++l) {
    ASSERT_EQ(int(pyr.sizes[l].width), ref.width) << "level " << l;
    ASSERT_EQ(int(pyr.sizes[l].height), ref.height) << "level " << l;
    const auto g = reference::gradients(ref);
    double max_i = 0, max_g = 0;
    for (size_t i = 0; i < ref.pixels.size(); ++i) {
      max_i = std::max(max_i, std::abs(gpu_i[pyr.offsets[l] + i] - ref.pixels[i]));
      max_g = std::max(max_g, std::abs(gpu_g[2 * (pyr.offsets[l] + i)] - g[2 * i]));
      max_g = std::max(max_g, std::abs(gpu_g[2 * (pyr.offsets[l] + i) + 1] - g[2 * i + 1]));
    }
    EXPECT_LE(max_i, 1e-4) << "intensity, level " << l << " of " << w << "x" << h;
    EXPECT_LE(max_g, 1e-4) << "gradient, level " << l << " of " << w << "x" << h;
    ref = reference::downsample(ref);
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, ImageKernels,
                         ::testing::Values(Size{1226, 370}, Size{741, 500}, Size{37, 19},
                                           Size{1, 1}, Size{640, 480}),
                         [](const auto& info) {
                           return std::to_string(info.param.w) + "x" + std::to_string(info.param.h);
                         });

TEST(ImageKernels, PyramidSizesHalveWithFloor) {
  auto s = vk::pyramid_sizes(1226, 370, 5);
  ASSERT_EQ(s.size(), 5u);
  EXPECT_EQ(s[1].width, 613u);
  EXPECT_EQ(s[1].height, 185u);
  EXPECT_EQ(s[2].width, 306u);
  EXPECT_EQ(s[2].height, 92u);
  EXPECT_EQ(s[4].width, 76u);
  EXPECT_EQ(s[4].height, 23u);
}

}  // namespace
}  // namespace flexvo
