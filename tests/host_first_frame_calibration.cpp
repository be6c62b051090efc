// First-frame calibration's fit (vo/first_frame_calibration.h) on exact synthetic matches: it
// recovers a known stereo3 roll and tilt, keeps pan at its start, and leaves theta0 when there
// are too few matches or no parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rigs/rig_model.h"
#include "support/test_support.h"
#include "vo/first_frame_calibration.h"

namespace flexvo {
namespace {

Rig stereo_rig() { return test::parallel_stereo_rig(640, 360, 500, 0.3); }

// Points 2-40 m in front of camera i, seen by camera j of the rig bent to theta_true: the
// matches a perfect matcher would return (normalised coordinates in both cameras).
// y_low..y_high: the range of normalised y (a symmetric band by default).
std::vector<StereoMatch> exact_matches(const RigModel& model, const Eigen::VectorXd& theta_true,
                                       int count, double y_low = -0.35, double y_high = 0.35) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5), v(y_low, y_high),
      inv_depth(1.0 / 40, 1.0 / 2);
  std::vector<StereoMatch> out;
  for (int n = 0; n < count; ++n) {
    const int i = n % 2, j = 1 - i;
    const Eigen::Isometry3d camj_from_cami =
        model.cam_from_rig(j, theta_true) * model.cam_from_rig(i, theta_true).inverse();
    const Eigen::Vector3d xi(1.2 * u(rng), v(rng), 1.0);
    const Eigen::Vector3d Xj = camj_from_cami * Eigen::Vector3d(xi / inv_depth(rng));
    out.push_back({i, j, xi, Xj / Xj.z()});
  }
  return out;
}

const double kDeg = M_PI / 180.0;

TEST(FirstFrameCalibration, FitRecoversKnownRollAndTiltAndKeepsPan) {
  const Rig rig = stereo_rig();
  const auto model = make_rig_model("stereo3", rig);
  ASSERT_EQ(model->param_names(), (std::vector<std::string>{"roll", "pan", "tilt"}));
  Eigen::VectorXd theta_true(3);
  theta_true << -0.42 * kDeg, 0.0, 0.53 * kDeg;  // paper-720p's bend at frame 0, pan at rest
  const auto matches = exact_matches(*model, theta_true, 400);
  const Eigen::VectorXd theta0 = Eigen::VectorXd::Zero(3);
  const Eigen::VectorXd fit = fit_static_params(matches, *model, {500.0, 500.0}, theta0);
  // The weak prior towards theta0 biases the optimum by ~1e-5 deg on 400 exact matches.
  EXPECT_NEAR(fit[0], theta_true[0], 1e-3 * kDeg);
  EXPECT_NEAR(fit[2], theta_true[2], 1e-3 * kDeg);
  EXPECT_EQ(fit[1], theta0[1]);

  // A pan bend is not fitted: pan stays where it started, whatever the matches say.
  Eigen::VectorXd theta_pan = theta_true;
  theta_pan[1] = 0.3 * kDeg;
  Eigen::VectorXd start = theta0;
  start[1] = -0.1 * kDeg;
  const Eigen::VectorXd fit_pan =
      fit_static_params(exact_matches(*model, theta_pan, 400), *model, {500.0, 500.0}, start);
  EXPECT_EQ(fit_pan[1], start[1]);
}

// What the fit gives for the other parameters depends on the pan it holds: a pan error tilts
// the epipolar lines by about pan * x * y / f, which roll takes up where the matches are not
// symmetric in y (here the lower half of the image, as a street's ground). So the pan settling
// refits them at each candidate pan (vo/odometry.cpp, settle_initial_pan): at the true pan the
// fit recovers roll and tilt, at rest pan roll is off by about pan times the mean y.
TEST(FirstFrameCalibration, RollAndTiltFollowTheHeldPan) {
  const Rig rig = stereo_rig();
  const auto model = make_rig_model("stereo3", rig);
  Eigen::VectorXd theta_true(3);
  theta_true << 0.33 * kDeg, -0.49 * kDeg, 0.58 * kDeg;  // paper-720p seed 7 at frame 0
  const auto matches = exact_matches(*model, theta_true, 400, 0.05, 0.35);
  Eigen::VectorXd at_truth = Eigen::VectorXd::Zero(3);
  at_truth[1] = theta_true[1];
  const Eigen::VectorXd fit_true = fit_static_params(matches, *model, {500.0, 500.0}, at_truth);
  EXPECT_NEAR(fit_true[0], theta_true[0], 1e-3 * kDeg);
  EXPECT_NEAR(fit_true[2], theta_true[2], 1e-3 * kDeg);
  EXPECT_EQ(fit_true[1], theta_true[1]);
  const Eigen::VectorXd fit_rest =
      fit_static_params(matches, *model, {500.0, 500.0}, Eigen::VectorXd::Zero(3));
  test::diagf("[ calibration ] roll at the true pan %.4f deg, at rest pan %.4f deg (true %.4f)\n",
              fit_true[0] / kDeg, fit_rest[0] / kDeg, theta_true[0] / kDeg);
  EXPECT_GT(std::abs(fit_rest[0] - theta_true[0]), 0.03 * kDeg);  // the bias the refit removes
  // Symmetric in y: the same pan error leaves roll alone.
  const auto symmetric = exact_matches(*model, theta_true, 400);
  EXPECT_NEAR(fit_static_params(symmetric, *model, {500.0, 500.0}, Eigen::VectorXd::Zero(3))[0],
              theta_true[0], 0.01 * kDeg);
}

// free_rotation names no pan: its pan direction (camera 1's toe-in, RigModel::pan_direction)
// is a combination of its parameters, here -cam1_ry. The fit holds that combination at its start
// and recovers the other two. Fitted freely, the toe-in is seen only through the small tilt it
// gives the epipolar lines (about pan x y / f px): exact matches find it, real ones as far as
// their errors let them (paper-720p's asymmetric flex, seed 41, 640x360: 0.035 deg off, and
// the run 0.685% of path where the settled pan gives 0.017%).
TEST(FirstFrameCalibration, FreeRotationHoldsCamera1sToeIn) {
  const Rig rig = stereo_rig();
  const auto model = make_rig_model("free_rotation", rig);
  const Eigen::VectorXd v = model->pan_direction();
  ASSERT_EQ(v.size(), 3);
  Eigen::VectorXd theta_true(3);
  theta_true << 0.13 * kDeg, -0.15 * kDeg, 0.53 * kDeg;  // paper-720p seed 41 at frame 0
  Eigen::VectorXd start = Eigen::VectorXd::Zero(3);
  start[1] = 0.05 * kDeg;
  const Eigen::VectorXd fit =
      fit_static_params(exact_matches(*model, theta_true, 400), *model, {500.0, 500.0}, start);
  EXPECT_NEAR(v.dot(fit), v.dot(start), 1e-12);
  EXPECT_NEAR(fit[0], theta_true[0], 0.01 * kDeg);
  EXPECT_NEAR(fit[2], theta_true[2], 0.01 * kDeg);
  // Symmetric in y, at the true toe-in: every parameter as it was.
  Eigen::VectorXd at_truth = Eigen::VectorXd::Zero(3);
  at_truth[1] = theta_true[1];
  const Eigen::VectorXd fit_true =
      fit_static_params(exact_matches(*model, theta_true, 400), *model, {500.0, 500.0}, at_truth);
  EXPECT_LT((fit_true - theta_true).cwiseAbs().maxCoeff(), 1e-3 * kDeg);
}

TEST(FirstFrameCalibration, TooFewMatchesOrNoParametersLeaveTheta0) {
  const Rig rig = stereo_rig();
  const auto model = make_rig_model("stereo3", rig);
  Eigen::VectorXd theta_true(3);
  theta_true << 0.5 * kDeg, 0.0, -0.5 * kDeg;
  Eigen::VectorXd theta0(3);
  theta0 << 0.01, 0.02, 0.03;
  EXPECT_EQ(
      fit_static_params(exact_matches(*model, theta_true, 29), *model, {500.0, 500.0}, theta0),
      theta0);
  EXPECT_NE(
      fit_static_params(exact_matches(*model, theta_true, 30), *model, {500.0, 500.0}, theta0),
      theta0);
  const auto rigid = make_rig_model("rigid", rig);
  const Eigen::VectorXd none;
  EXPECT_EQ(
      fit_static_params(exact_matches(*rigid, none, 100), *rigid, {500.0, 500.0}, none).size(), 0);
}

}  // namespace
}  // namespace flexvo
