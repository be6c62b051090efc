// The host-kernel contract: a KernelSpec against the shader's SPIR-V, a dispatch against the
// kernel; every mismatch is a flexvo::Error with an exact message, also in Release builds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "layouts.h"
#include "runtime/buffer.h"
#include "runtime/error.h"
#include "runtime/kernel.h"
#include "runtime/shader_interface.h"
#include "runtime/shaders.h"
#include "runtime/stream.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

using test::error_of;

// u8_to_float (IMAGE_OP_BINDINGS buffers, gpu::ConvertParams) as a host might misdeclare it.
vk::KernelSpec convert_spec(uint32_t num_buffers, uint32_t push_constant_bytes) {
  vk::KernelSpec s;
  s.name = "u8_to_float";
  s.num_buffers = num_buffers;
  s.push_constant_bytes = push_constant_bytes;
  s.local_size = {16, 8, 1};
  return s;
}

TEST(KernelContract, EveryEmbeddedKernelDeclaresBindingsZeroToN) {
  for (auto name : shaders::names()) {
    const auto in = vk::shader_interface(std::string(name), shaders::spirv(name));
    ASSERT_FALSE(in.bindings.empty()) << name;
    for (size_t i = 0; i < in.bindings.size(); ++i) EXPECT_EQ(in.bindings[i], i) << name;
    EXPECT_GT(in.push_constant_bytes, 0u) << name;
  }
}

TEST(KernelContract, SpecAgainstShaderIsChecked) {
  auto& ctx = test::context();
  EXPECT_EQ(error_of([&] { vk::Kernel k(ctx, convert_spec(3, sizeof(gpu::ConvertParams))); }),
            "kernel u8_to_float: the host gives num_buffers = 3, the shader declares bindings "
            "0..1");
  EXPECT_EQ(error_of([&] { vk::Kernel k(ctx, convert_spec(IMAGE_OP_BINDINGS, 8)); }),
            "kernel u8_to_float: the host gives push_constant_bytes = 8, the shader's push "
            "constants are 16 bytes");
  EXPECT_EQ(error_of([&] {
              vk::Kernel k(ctx, convert_spec(IMAGE_OP_BINDINGS, sizeof(gpu::ConvertParams)));
            }),
            "(no error)");
}

TEST(KernelContract, DispatchAgainstKernelIsChecked) {
  auto& ctx = test::context();
  vk::Kernel k(ctx, convert_spec(IMAGE_OP_BINDINGS, sizeof(gpu::ConvertParams)));
  vk::Buffer src(ctx, 64), dst(ctx, 256);
  src.fill_zero();
  vk::Stream s(ctx);
  const gpu::ConvertParams p{8, 8, 8, 0};
  EXPECT_EQ(error_of([&] { s.dispatch(k, {{IMAGE_OP_SRC, &src}}, p, {1, 1, 1}); }),
            "kernel u8_to_float: binding 1 not given");
  EXPECT_EQ(error_of([&] {
              s.dispatch(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_SRC, &dst}}, p, {1, 1, 1});
            }),
            "kernel u8_to_float: binding 0 given twice");
  EXPECT_EQ(error_of([&] {
              s.dispatch(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}, {2, &dst}}, p, {1, 1, 1});
            }),
            "kernel u8_to_float: binding 2 given, the kernel has bindings 0..1");
  EXPECT_EQ(error_of([&] {
              s.dispatch(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, nullptr}}, p, {1, 1, 1});
            }),
            "kernel u8_to_float: binding 1 given no buffer");
  const gpu::DownsampleParams wrong{};
  EXPECT_EQ(error_of([&] {
              s.dispatch(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, wrong, {1, 1, 1});
            }),
            "kernel u8_to_float: dispatched with 24 push-constant bytes, the kernel takes 16");
  EXPECT_EQ(error_of([&] { s.end_stage(); }), "Stream::end_stage: no stage is open");
  EXPECT_EQ(s.dispatch_count(), 0u);  // nothing was recorded

  // Bindings by name in any order.
  s.dispatch(k, {{IMAGE_OP_DST, &dst}, {IMAGE_OP_SRC, &src}}, p, {1, 1, 1});
  s.submit_and_wait();
  EXPECT_EQ(s.dispatch_count(), 1u);
  EXPECT_EQ(dst.download_vector<float>(64), std::vector<float>(64, 0.0f));
}

// An indirect dispatch runs the workgroup counts found in its buffer when it runs: here written
// by an update recorded before it in the same submission, one 16x8 workgroup of a 32x16 image.
TEST(StreamIndirect, DispatchRunsTheSizesWrittenBeforeIt) {
  auto& ctx = test::context();
  vk::Kernel k(ctx, convert_spec(IMAGE_OP_BINDINGS, sizeof(gpu::ConvertParams)));
  std::vector<uint8_t> pixels(32 * 16);
  for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<uint8_t>(i % 251);
  vk::Buffer src(ctx, pixels.size()), dst(ctx, pixels.size() * sizeof(float)),
      sizes(ctx, 4 * sizeof(uint32_t));
  src.upload(pixels.data(), pixels.size());
  sizes.fill_zero();
  vk::Stream s(ctx);
  s.fill(dst, 0xffffffffu);  // NaN: a pixel no workgroup wrote
  const uint32_t one[3] = {1, 1, 1};
  s.update(sizes, one, sizeof(one), sizeof(uint32_t));
  s.dispatch_indirect(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}},
                      gpu::ConvertParams{32, 16, 32, 0}, sizes, sizeof(uint32_t));
  s.submit_and_wait();
  EXPECT_EQ(s.dispatch_count(), 1u);
  const auto out = dst.download_vector<float>(pixels.size());
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x) {
      const float v = out[y * 32 + x];
      if (x < 16 && y < 8) EXPECT_EQ(v, float(pixels[y * 32 + x])) << x << "," << y;
      else EXPECT_TRUE(std::isnan(v)) << x << "," << y;
    }
}

TEST(StreamIndirect, BadSizesAndUpdatesAreRefused) {
  auto& ctx = test::context();
  vk::Kernel k(ctx, convert_spec(IMAGE_OP_BINDINGS, sizeof(gpu::ConvertParams)));
  vk::Buffer src(ctx, 64), dst(ctx, 256), sizes(ctx, 12);
  vk::Stream s(ctx);
  const gpu::ConvertParams p{8, 8, 8, 0};
  EXPECT_EQ(error_of([&] {
              s.dispatch_indirect(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, p, sizes, 4);
            }),
            "kernel u8_to_float: indirect dispatch sizes at byte 4 of a 12-byte buffer");
  EXPECT_EQ(error_of([&] {
              s.dispatch_indirect(k, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, p, sizes, 2);
            }),
            "kernel u8_to_float: indirect dispatch sizes at byte 2 of a 12-byte buffer");
  const uint32_t words[4] = {};
  EXPECT_EQ(error_of([&] { s.update(sizes, words, sizeof(words)); }),
            "Stream::update: 16 bytes at byte 0 of a 12-byte buffer (a multiple of 4, at most "
            "65536, inside the buffer)");
  EXPECT_EQ(error_of([&] { s.update(sizes, words, 6); }),
            "Stream::update: 6 bytes at byte 0 of a 12-byte buffer (a multiple of 4, at most "
            "65536, inside the buffer)");
  EXPECT_EQ(s.dispatch_count(), 0u);
}

}  // namespace
}  // namespace flexvo
