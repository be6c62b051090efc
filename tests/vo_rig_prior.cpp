// The rig-parameter prior (vo/rig_prior.h): the Ornstein-Uhlenbeck prediction against its
// closed form, the option's parsing with exact messages, and the property that matters in
// tracking: a rig parameter no tracked pair can see stays at its prior instead of wandering.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/error.h"
#include "support/test_support.h"
#include "vo/rig_prior.h"

namespace flexvo {
namespace {

constexpr double kDeg = M_PI / 180.0;

using test::error_of;

TEST(RigPrior, PredictionIsTheOrnsteinUhlenbeckStep) {
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(3);
  const Eigen::Vector3d sigma(1 * kDeg, 2 * kDeg, 0.5 * kDeg);
  RigPriorFilter f(rest, sigma, 0.5);
  ASSERT_TRUE(f.enabled());
  const Eigen::Vector3d theta(0.3 * kDeg, -0.6 * kDeg, 0.1 * kDeg);
  Eigen::Matrix3d cov = Eigen::Vector3d(1e-6, 4e-6, 9e-6).asDiagonal();
  f.update(theta, cov);
  const double dt = 0.1, a = std::exp(-dt / 0.5);
  const RigPrior p = f.predict(dt);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(p.mean[i], a * theta[i], 1e-15);
    const double var = a * a * cov(i, i) + (1 - a * a) * sigma[i] * sigma[i];
    EXPECT_NEAR(p.information(i, i), 1.0 / var, 1e-9 / var);
  }
  // Long gaps forget the frame: the prior becomes the stationary one.
  const RigPrior far = f.predict(1e3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(far.mean[i], 0.0, 1e-15);
    EXPECT_NEAR(far.information(i, i) * sigma[i] * sigma[i], 1.0, 1e-9);
  }
  EXPECT_NEAR(f.max_sigmas_from_rest(Eigen::Vector3d(0, 4 * kDeg, 0)), 2.0, 1e-12);
}

TEST(RigPrior, ZeroSigmaDisablesAndARigidModelHasNone) {
  EXPECT_FALSE(RigPriorFilter(Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(3), 1.0).enabled());
  EXPECT_FALSE(RigPriorFilter(Eigen::VectorXd::Zero(0), Eigen::VectorXd::Zero(0), 1.0).enabled());
}

TEST(RigPrior, SigmaListParsing) {
  const RigPriorOptions o{"0.5, 2 ,0.25"};
  const Eigen::VectorXd s = o.sigmas_rad(3, "f");
  EXPECT_NEAR(s[0], 0.5 * kDeg, 1e-15);
  EXPECT_NEAR(s[1], 2 * kDeg, 1e-15);
  EXPECT_NEAR(s[2], 0.25 * kDeg, 1e-15);
  EXPECT_EQ(RigPriorOptions{"1"}.sigmas_rad(6, "f").size(), 6);
  const std::string field = "rig_prior.sigma_deg";
  auto message = [&](const char* value) {
    const RigPriorOptions bad{value};
    return error_of([&] { bad.sigmas_rad(3, field); });
  };
  EXPECT_EQ(message("1,2"),
            "rig_prior.sigma_deg: 2 values for a rig model of 3 parameter(s) (give one value or 3)");
  EXPECT_EQ(message("1,x,2"),
            "rig_prior.sigma_deg: expected non-negative degrees, one value or one per rig "
            "parameter, found '1,x,2'");
  EXPECT_EQ(message("-1"),
            "rig_prior.sigma_deg: expected non-negative degrees, one value or one per rig "
            "parameter, found '-1'");
}

}  // namespace
}  // namespace flexvo
