// Context, device selection, buffers and timestamps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "runtime/buffer.h"
#include "runtime/error.h"
#include "runtime/shaders.h"
#include "runtime/stream.h"
#include "runtime/image_ops.h"
#include "runtime/kernel.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

TEST(Runtime, DeviceInfoIsSane) {
  const auto& info = test::context().info();
  EXPECT_FALSE(info.name.empty());
  EXPECT_GT(info.subgroup_size, 0u);
  EXPECT_GT(info.max_workgroup_invocations, 127u);
  EXPECT_FALSE(describe(info).empty());
}

TEST(Runtime, ListDevicesFindsTheContextDevice) {
  const auto devices = vk::list_devices();
  ASSERT_FALSE(devices.empty());
  bool found = false;
  for (const auto& d : devices) found |= d.name == test::context().info().name;
  EXPECT_TRUE(found);
}

TEST(Runtime, UnknownDeviceNameIsAClearError) {
  vk::ContextOptions o;
  o.device = "no-such-gpu-xyz";
  EXPECT_TRUE(
      test::error_contains([&] { vk::Context ctx(o); },
                           {"FLEXVO_DEVICE=no-such-gpu-xyz matches no usable Vulkan device"}));
}

TEST(Runtime, ValidationSettingIsChecked) {
  const char* before = std::getenv("FLEXVO_VALIDATION");
  const std::string saved = before ? before : "";
  setenv("FLEXVO_VALIDATION", "yes", 1);
  EXPECT_EQ(test::error_of([] { vk::ContextOptions::from_env(); }),
            "FLEXVO_VALIDATION=yes: expected 0 (off), 1 (validation) or gpu (validation with "
            "GPU-assisted checks)");
  setenv("FLEXVO_VALIDATION", "gpu", 1);
  const auto gpu = vk::ContextOptions::from_env();
  EXPECT_TRUE(gpu.validation && gpu.gpu_assisted);
  setenv("FLEXVO_VALIDATION", "0", 1);
  EXPECT_FALSE(vk::ContextOptions::from_env().validation);
  if (before) setenv("FLEXVO_VALIDATION", saved.c_str(), 1);
  else unsetenv("FLEXVO_VALIDATION");
}

TEST(Runtime, DeviceByIndexAndSubstring) {
  vk::ContextOptions o;
  o.device = std::to_string(test::context().info().index);
  vk::Context by_index(o);
  EXPECT_EQ(by_index.info().name, test::context().info().name);
  o.device = test::context().info().name.substr(0, 4);
  vk::Context by_name(o);
  EXPECT_EQ(by_name.info().name.substr(0, 4), o.device);
}

TEST(Runtime, BufferRoundTripAndCopy) {
  auto& ctx = test::context();
  std::vector<uint32_t> data(1001);
  for (size_t i = 0; i < data.size(); ++i) data[i] = uint32_t(i * 2654435761u);
  vk::Buffer a(ctx, data.size() * 4), b(ctx, data.size() * 4);
  a.upload(std::span<const uint32_t>(data));
  vk::Stream s(ctx);
  s.copy(a, b, data.size() * 4);
  s.fill(a, 0u, 16);
  s.submit_and_wait();
  EXPECT_EQ(b.download_vector<uint32_t>(data.size()), data);
  auto head = a.download_vector<uint32_t>(5);
  EXPECT_EQ(head[0], 0u);
  EXPECT_EQ(head[3], 0u);
  EXPECT_EQ(head[4], data[4]);
}

TEST(Runtime, EveryEmbeddedShaderIsValidSpirv) {
  const auto names = shaders::names();
  EXPECT_GE(names.size(), 5u);
  for (auto n : names) {
    const auto words = shaders::spirv(n);
    ASSERT_GT(words.size(), 5u) << n;
    EXPECT_EQ(words[0], 0x07230203u) << n;  // SPIR-V magic
  }
  FLEXVO_EXPECT_ERROR(shaders::spirv("nope"), "no embedded shader named 'nope'");
}

TEST(Runtime, StageTimesAreReported) {
  auto& ctx = test::context();
  vk::ImageOps ops(ctx);
  auto pyr = ops.make_pyramid(640, 480, 5);
  std::vector<uint8_t> px(640 * 480, 7);
  ops.upload_u8(pyr, px.data(), 640);
  vk::Stream s(ctx);
  s.begin_stage("pyramid");
  ops.record_build(s, pyr);
  s.end_stage();
  s.submit_and_wait();
  ASSERT_EQ(s.stage_times().size(), 1u);
  EXPECT_EQ(s.stage_times()[0].name, "pyramid");
  if (ctx.info().timestamp_valid_bits > 0) {
    EXPECT_GE(s.stage_times()[0].gpu_ms, 0.0);
    EXPECT_LT(s.stage_times()[0].gpu_ms, 10000.0);
  } else {
    EXPECT_TRUE(std::isnan(s.stage_times()[0].gpu_ms));
  }
  EXPECT_EQ(s.dispatch_count(), 1u + 4u + 5u);
}

}  // namespace
}  // namespace flexvo

namespace flexvo {
namespace {

// The messenger really captures validation errors (so a silent suite means a clean one).
TEST(Runtime, ValidationMessagesAreCaptured) {
  if (!test::context().validation_enabled()) GTEST_SKIP() << "validation layer not installed";
  vk::ContextOptions o;
  o.validation = true;
  vk::Context ctx(o);
  VkBufferCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  ci.size = 0;  // invalid: VUID-VkBufferCreateInfo-size-00912
  ci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer b = VK_NULL_HANDLE;
  vkCreateBuffer(ctx.device(), &ci, nullptr, &b);
  if (b) vkDestroyBuffer(ctx.device(), b, nullptr);
  EXPECT_GE(ctx.validation_message_count(), 1u);
}

// Validation includes synchronisation validation: a dispatch that reads what the one before it
// wrote is clean with the barrier the stream records between them, and a read-after-write
// hazard without it (what a wrong dispatch_concurrent would do).
TEST(Runtime, SynchronizationValidationReportsAMissingBarrier) {
  if (!test::context().validation_enabled()) GTEST_SKIP() << "validation layer not installed";
  vk::ContextOptions o;
  o.validation = true;
  vk::Context ctx(o);
  vk::Kernel convert(ctx, {"u8_to_float", IMAGE_OP_BINDINGS, sizeof(gpu::ConvertParams), {8, 8, 1}, {}});
  vk::Buffer a(ctx, 16 * 16 * sizeof(float)), b(ctx, 16 * 16 * sizeof(float)),
      c(ctx, 16 * 16 * sizeof(float));
  const gpu::ConvertParams p{16, 16, 16, 0};
  const auto groups = convert.groups_for(16, 16);
  vk::Stream s(ctx);
  s.dispatch(convert, {{IMAGE_OP_SRC, &a}, {IMAGE_OP_DST, &b}}, p, groups);
  s.dispatch(convert, {{IMAGE_OP_SRC, &b}, {IMAGE_OP_DST, &c}}, p, groups);
  s.submit_and_wait();
  EXPECT_EQ(ctx.validation_message_count(), 0u);
  s.dispatch(convert, {{IMAGE_OP_SRC, &a}, {IMAGE_OP_DST, &b}}, p, groups);
  s.dispatch_concurrent(convert, {{IMAGE_OP_SRC, &b}, {IMAGE_OP_DST, &c}}, p, groups);
  s.submit_and_wait();
  ASSERT_EQ(ctx.validation_message_count(), 1u);
  EXPECT_NE(ctx.validation_messages()[0].find("SYNC-HAZARD-READ-AFTER-WRITE"), std::string::npos)
      << ctx.validation_messages()[0];
}

// GPU-assisted validation (FLEXVO_VALIDATION=gpu) instruments the shaders: a kernel that reads
// past the end of a buffer too small for its image is reported.
TEST(Runtime, GpuAssistedValidationReportsAnOutOfBoundsRead) {
  if (!test::context().validation_enabled()) GTEST_SKIP() << "validation layer not installed";
  vk::ContextOptions o;
  o.validation = true;
  o.gpu_assisted = true;
  vk::Context ctx(o);
  vk::Kernel convert(ctx, {"u8_to_float", IMAGE_OP_BINDINGS, sizeof(gpu::ConvertParams), {8, 8, 1}, {}});
  vk::Buffer src(ctx, 16 * 8), dst(ctx, 16 * 16 * sizeof(float));  // src: half the image
  vk::Stream s(ctx);
  s.dispatch(convert, {{IMAGE_OP_SRC, &src}, {IMAGE_OP_DST, &dst}}, gpu::ConvertParams{16, 16, 16, 0}, convert.groups_for(16, 16));
  s.submit_and_wait();
  ASSERT_GE(ctx.validation_message_count(), 1u);
  const std::string m = ctx.validation_messages()[0];
  EXPECT_NE(m.find("VUID-vkCmdDispatch-None-02706"), std::string::npos) << m;
  EXPECT_NE(m.find("access out of bounds. Descriptor size is 128"), std::string::npos) << m;
}

}  // namespace
}  // namespace flexvo
