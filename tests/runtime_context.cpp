// Context, device selection, buffers and timestamps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "runtime/buffer.h"
#include "runtime/error.h"
#include "runtime/shaders.h"
#include "runtime/stream.h"
#include "runtime/image_ops.h"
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

}  // namespace
}  // namespace flexvo
