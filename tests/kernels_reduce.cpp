// The two-pass 29-float reduction against a double sum, for both variants.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "runtime/error.h"
#include "runtime/reduce.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

struct Case {
  vk::ReduceVariant variant;
  uint32_t count;
};

class Reduction : public ::testing::TestWithParam<Case> {};

TEST_P(Reduction, MatchesDoubleSum) {
  auto& ctx = test::context();
  const auto [variant, count] = GetParam();
  if (variant == vk::ReduceVariant::kSubgroup && !ctx.info().subgroup_arithmetic)
    GTEST_SKIP() << "device has no subgroup arithmetic in compute shaders";
  std::mt19937 rng(42 + count);
  // Positive values of very different magnitudes per component (as J^T W J terms are), so the
  // relative error is meaningful.
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> data(size_t(count) * vk::kReduceWidth);
  std::vector<double> expected(vk::kReduceWidth, 0.0);
  for (uint32_t e = 0; e < count; ++e)
    for (uint32_t c = 0; c < vk::kReduceWidth; ++c) {
      const float v = u(rng) * std::pow(10.0f, float(int(c % 7) - 3));
      data[size_t(e) * vk::kReduceWidth + c] = v;
      expected[c] += v;
    }
  vk::Buffer src(ctx, data.size() * sizeof(float));
  src.upload(std::span<const float>(data));
  vk::Reducer reducer(ctx, variant);
  ASSERT_EQ(reducer.variant(), variant);
  vk::Stream stream(ctx);
  const auto got = reducer.sum(stream, src, count);
  for (uint32_t c = 0; c < vk::kReduceWidth; ++c) {
    const double rel = std::abs(got[c] - expected[c]) / std::abs(expected[c]);
    EXPECT_LE(rel, 1e-6) << "component " << c << ": " << got[c] << " vs " << expected[c];
  }
  // Deterministic: the same input gives bit-identical sums.
  const auto again = reducer.sum(stream, src, count);
  for (uint32_t c = 0; c < vk::kReduceWidth; ++c) EXPECT_EQ(got[c], again[c]);
}

INSTANTIATE_TEST_SUITE_P(
    Variants, Reduction,
    ::testing::Values(Case{vk::ReduceVariant::kShared, 1000000}, Case{vk::ReduceVariant::kSubgroup, 1000000},
                      Case{vk::ReduceVariant::kShared, 1}, Case{vk::ReduceVariant::kSubgroup, 1},
                      Case{vk::ReduceVariant::kShared, 703}, Case{vk::ReduceVariant::kSubgroup, 129}),
    [](const auto& info) {
      return std::string(info.param.variant == vk::ReduceVariant::kShared ? "shared" : "subgroup") +
             "_" + std::to_string(info.param.count);
    });

TEST(Reduction, RejectsNonPowerOfTwoWorkgroup) {
  FLEXVO_EXPECT_ERROR(vk::Reducer r(test::context(), vk::ReduceVariant::kShared, 100),
                      "reduction workgroup size must be a power of two, got 100");
}

}  // namespace
}  // namespace flexvo
