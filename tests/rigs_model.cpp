// Rig models (§3.3): theta = 0 reproduces the calibration, hand-computed poses, analytic
// d xi / d theta and the pair Jacobian of eq. 7 against central differences, pan correction.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rigs/rig_model.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

Rig kitti_like_rig() { return test::parallel_stereo_rig(640, 480, 500, 0.54); }

// Three cameras with rotated, displaced mounts, so no convention hides behind an identity.
Rig general_rig(int n) {
  Rig rig;
  for (int c = 0; c < n; ++c) {
    CameraCalibration cam;
    cam.name = "cam" + std::to_string(c);
    cam.width = 100;
    cam.height = 80;
    cam.fx = cam.fy = 90;
    cam.cx = 49.5;
    cam.cy = 39.5;
    Vec6 xi;
    xi << 0.3 * c, -0.1 * c, 0.05 * c, 0.2 * c, -0.4 * c + 0.1, 0.1;
    cam.rig_from_cam = se3_exp(xi);
    rig.cameras.push_back(cam);
  }
  return rig;
}

double max_abs_diff(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

Eigen::VectorXd random_theta(std::mt19937& rng, int k, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Eigen::VectorXd t(k);
  for (int i = 0; i < k; ++i) t[i] = u(rng);
  return t;
}

const char* kModels[] = {"rigid", "stereo5", "stereo3", "free_rotation"};

TEST(RigModel, RestReproducesCalibration) {
  for (const char* name : kModels) {
    for (const Rig& rig : {kitti_like_rig(), general_rig(2)}) {
      const auto model = make_rig_model(name, rig);
      ASSERT_EQ(model->rest_params().size(), model->num_params());
      ASSERT_EQ(static_cast<int>(model->param_names().size()), model->num_params());
      for (int c = 0; c < rig.num_cameras(); ++c)
        EXPECT_LT(max_abs_diff(model->cam_from_rig(c, model->rest_params()), rig.cam_from_rig(c)),
                  1e-15)
            << name;
    }
  }
}

TEST(RigModel, Stereo3MatchesHandComputedPoses) {
  const Rig rig = kitti_like_rig();
  const auto model = make_rig_model("stereo3", rig);
  const double pan = 0.2;
  Eigen::Vector3d theta(0, pan, 0);
  // Camera 0 turns right by pan/2 about its y axis, camera 1 left by pan/2 (toe-in).
  const double c = std::cos(pan / 2), s = std::sin(pan / 2);
  Eigen::Matrix3d cam0_from_rig;
  cam0_from_rig << c, 0, -s, 0, 1, 0, s, 0, c;  // Ry(pan/2)^T
  const Eigen::Isometry3d p0 = model->cam_from_rig(0, theta);
  EXPECT_LT((p0.linear() - cam0_from_rig).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(p0.translation().norm(), 1e-15);
  const Eigen::Isometry3d rig_from_cam0 = p0.inverse();
  EXPECT_NEAR(rig_from_cam0.linear()(0, 2), s, 1e-15);  // optical axis towards +x
  const Eigen::Isometry3d rig_from_cam1 = model->cam_from_rig(1, theta).inverse();
  EXPECT_NEAR(rig_from_cam1.linear()(0, 2), -s, 1e-15);  // towards -x
  EXPECT_LT((rig_from_cam1.translation() - Eigen::Vector3d(0.54, 0, 0)).norm(), 1e-15);
  // Mean viewing direction stays +z, orthogonal to the baseline.
  const Eigen::Vector3d mean_dir = rig_from_cam0.linear().col(2) + rig_from_cam1.linear().col(2);
  EXPECT_NEAR(mean_dir.normalized().dot(Eigen::Vector3d::UnitX()), 0.0, 1e-15);

  // Roll and tilt, composed in the documented order: B = Rz(roll) Ry(pan) Rx(tilt), R = B^T.
  theta << 0.1, -0.06, 0.04;
  const Eigen::Matrix3d b1 = (Eigen::AngleAxisd(-0.05, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(-0.02, Eigen::Vector3d::UnitX()))
                                 .toRotationMatrix();
  Eigen::Isometry3d expect1 = Eigen::Isometry3d::Identity();
  expect1.linear() = b1.transpose();
  expect1.translation() = b1.transpose() * Eigen::Vector3d(-0.54, 0, 0);
  EXPECT_LT(max_abs_diff(model->cam_from_rig(1, theta), expect1), 1e-15);
}

TEST(RigModel, Stereo5AndFreeRotationMatchHandComputedPoses) {
  const Rig rig = kitti_like_rig();
  const auto s5 = make_rig_model("stereo5", rig);
  Eigen::VectorXd theta(5);
  theta << 0.01, 0.02, 0.03, 0.04, 0.05;
  for (int c = 0; c < 2; ++c) {
    const Eigen::Matrix3d b = camera_body_rotation(theta[2 * c], theta[2 * c + 1], theta[4]);
    Eigen::Isometry3d expect = Eigen::Isometry3d::Identity();
    expect.linear() = b.transpose();
    expect.translation() = b.transpose() * Eigen::Vector3d(-0.54 * c, 0, 0);
    EXPECT_LT(max_abs_diff(s5->cam_from_rig(c, theta), expect), 1e-15);
  }
  // A pure tilt turns the optical axis up (-y).
  theta << 0, 0, 0, 0, 0.1;
  EXPECT_NEAR(s5->cam_from_rig(0, theta).inverse().linear()(1, 2), -std::sin(0.1), 1e-15);

  const auto fr = make_rig_model("free_rotation", general_rig(3));
  Eigen::VectorXd w = Eigen::VectorXd::Zero(6);
  w[5] = 0.3;  // camera 2 turns by 0.3 rad about its z axis
  Eigen::Isometry3d expect = general_rig(3).cam_from_rig(2);
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  expect.linear() = rz * expect.linear();
  expect.translation() = rz * expect.translation();
  EXPECT_LT(max_abs_diff(fr->cam_from_rig(2, w), expect), 1e-15);
  EXPECT_LT(max_abs_diff(fr->cam_from_rig(1, w), general_rig(3).cam_from_rig(1)), 1e-15);
}

TEST(RigModel, DxiDthetaMatchesCentralDifferences) {
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (const char* name : kModels) {
    const Rig rig = general_rig(std::string(name) == "free_rotation" ? 3 : 2);
    const auto model = make_rig_model(name, rig);
    const int k = model->num_params();
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::VectorXd theta = random_theta(rng, k, trial == 0 ? 0.0 : 0.5);
      for (int c = 0; c < rig.num_cameras(); ++c) {
        const Mat6X J = model->dxi_dtheta(c, theta);
        ASSERT_EQ(J.cols(), k);
        const Eigen::Isometry3d inv = model->cam_from_rig(c, theta).inverse();
        auto xi = [&](const Eigen::VectorXd& th) -> Eigen::VectorXd {
          return se3_log(model->cam_from_rig(c, th) * inv);
        };
        EXPECT_TRUE(test::jacobian_matches(J, xi, theta, h, 1e-8)) << name << " cam " << c;
      }
    }
  }
}

TEST(RigModel, PairJacobianMatchesCentralDifferences) {
  std::mt19937 rng(12);
  const double h = 1e-6;
  for (const char* name : kModels) {
    const Rig rig = general_rig(std::string(name) == "free_rotation" ? 3 : 2);
    const auto model = make_rig_model(name, rig);
    const int k = model->num_params();
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::VectorXd theta_i = random_theta(rng, k, 0.3);
      const Eigen::VectorXd theta_j = random_theta(rng, k, 0.3);
      Vec6 z;
      z << 0.5, -0.2, 1.0, 0.1, 0.3, -0.2;
      const Eigen::Isometry3d rigj_from_rigi = se3_exp(z * (trial + 1) * 0.5);
      for (int ci = 0; ci < rig.num_cameras(); ++ci) {
        for (int cj = 0; cj < rig.num_cameras(); ++cj) {
          auto pose = [&](const Vec6& dz, const Eigen::VectorXd& tj) {
            return model->cam_from_rig(cj, tj) * se3_exp(dz) * rigj_from_rigi *
                   model->cam_from_rig(ci, theta_i).inverse();
          };
          const Mat6X A = pair_jacobian(*model, ci, theta_i, cj, theta_j, rigj_from_rigi);
          ASSERT_EQ(A.cols(), 6 + k);
          const Eigen::Isometry3d inv = pose(Vec6::Zero(), theta_j).inverse();
          // Unknowns (zeta, theta_j) about (0, theta_j).
          Eigen::VectorXd x = Eigen::VectorXd::Zero(6 + k);
          x.tail(k) = theta_j;
          auto xi = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
            return se3_log(pose(v.head<6>(), v.tail(k)) * inv);
          };
          EXPECT_TRUE(test::jacobian_matches(A, xi, x, h, 1e-7))
              << name << " pair " << ci << "->" << cj;
        }
      }
    }
  }
}

TEST(RigModel, Stereo3PanCorrectionFollowsEquations8To10) {
  RigModelOptions options;
  options.pan_lambda = 0.25;
  const auto model = make_rig_model("stereo3", kitti_like_rig(), options);
  double avg = 0.0;
  const double pans[] = {0.02, 0.02, -0.01, 0.05};
  for (double pan : pans) {
    Eigen::VectorXd theta(3);
    theta << 0.1, pan, -0.2;
    model->post_step(theta);
    avg = 0.75 * avg + 0.25 * pan;
    EXPECT_NEAR(theta[1], pan - avg, 1e-15);
    EXPECT_EQ(theta[0], 0.1);
    EXPECT_EQ(theta[2], -0.2);
  }
  // The paper's lambda, 0.1 (the default is 0: off, docs/decisions.md "Pan correction off").
  RigModelOptions paper;
  paper.pan_lambda = 0.1;
  const auto def = make_rig_model("stereo3", kitti_like_rig(), paper);
  Eigen::VectorXd theta(3);
  theta << 0, 0.1, 0;
  def->post_step(theta);
  EXPECT_NEAR(theta[1], 0.1 - 0.01, 1e-15);
}

// The pan direction toes camera 1 in towards camera 0 by one radian per unit: the relative
// rotation of the two cameras changes by a rotation about z1 x d (camera 1's optical axis and
// the unit direction to camera 0's centre orthogonal to it), the pan that static stereo cannot
// tell from an inverse-depth offset. stereo3's is its pan and stereo5's half of each camera's
// (a rig whose baseline is along x); free_rotation's, with two cameras, camera 1's rotation
// about that axis on any mount.
TEST(RigModel, PanDirectionTurnsCamera1TowardsCamera0) {
  struct Case {
    const char* model;
    Rig rig;
  };
  for (const Case& c :
       {Case{"stereo3", kitti_like_rig()}, Case{"stereo5", kitti_like_rig()},
        Case{"free_rotation", kitti_like_rig()}, Case{"free_rotation", general_rig(2)}}) {
    const auto model = make_rig_model(c.model, c.rig);
    const Eigen::VectorXd v = model->pan_direction();
    ASSERT_EQ(v.size(), model->num_params()) << c.model;
    const Eigen::VectorXd rest = model->rest_params();
    auto cam1_from_cam0 = [&](const Eigen::VectorXd& th) {
      return model->cam_from_rig(1, th) * model->cam_from_rig(0, th).inverse();
    };
    const Eigen::Isometry3d at_rest = cam1_from_cam0(rest);
    Eigen::Vector3d d = at_rest.translation();  // camera 0's centre in camera 1's frame
    d.z() = 0.0;
    const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(d.normalized());
    const double eps = 1e-4;
    // Camera 1's view of camera 0 turned by exp(eps axis) in camera 1's rest frame: the
    // relative rotation loses that turn (both cameras' share of it, for stereo3).
    const Eigen::Matrix3d turn =
        (cam1_from_cam0(rest + eps * v).linear() * at_rest.linear().transpose()).transpose();
    const Eigen::Vector3d w = so3_log(turn);
    EXPECT_LT((w - eps * axis).norm(), 1e-9 * 1e4 * eps) << c.model << " " << w.transpose();
  }
  // KITTI's layout (camera 1 at +x): a toe-in turns camera 1 to its left, a negative cam1_ry,
  // and camera 0's optical axis then appears to the right of where it was in camera 1.
  for (const char* name : {"stereo3", "stereo5", "free_rotation"}) {
    const auto model = make_rig_model(name, kitti_like_rig());
    const Eigen::VectorXd v = model->pan_direction();
    Eigen::VectorXd expected(model->num_params());
    if (std::string(name) == "stereo3") expected << 0, 1, 0;
    if (std::string(name) == "stereo5") expected << 0, 0.5, 0, -0.5, 0;  // both toe in
    if (std::string(name) == "free_rotation") expected << 0, -1, 0;
    EXPECT_LT((v - expected).norm(), 1e-15) << name << " " << v.transpose();
    const double eps = 1e-4;
    auto axis0_in_cam1 = [&](const Eigen::VectorXd& th) {
      const Eigen::Isometry3d t = model->cam_from_rig(1, th) * model->cam_from_rig(0, th).inverse();
      return Eigen::Vector3d(t.linear() * Eigen::Vector3d::UnitZ());
    };
    const Eigen::Vector3d moved =
        axis0_in_cam1(eps * v) - axis0_in_cam1(Eigen::VectorXd::Zero(model->num_params()));
    EXPECT_LT((moved - Eigen::Vector3d(eps, 0, 0)).norm(), 1e-3 * eps)
        << name << " " << moved.transpose();
  }
  EXPECT_EQ(make_rig_model("rigid", kitti_like_rig())->pan_direction().size(), 0);
  EXPECT_EQ(make_rig_model("stereo5", general_rig(2))->pan_direction().size(), 0);  // not along x
  EXPECT_EQ(make_rig_model("free_rotation", general_rig(3))->pan_direction().size(), 0);
}

TEST(RigModel, BadNamesAndRigsAreReported) {
  auto message = [](const std::string& name, const Rig& rig, RigModelOptions o = {}) {
    return test::error_of([&] { make_rig_model(name, rig, o); });
  };
  EXPECT_EQ(message("bendy", kitti_like_rig()),
            "rig model: expected one of rigid, stereo5, stereo3, free_rotation, found 'bendy'");
  EXPECT_EQ(message("stereo3", general_rig(3)),
            "rig model 'stereo3': expected a rig of 2 cameras, found 3");
  EXPECT_EQ(message("stereo5", general_rig(1)),
            "rig model 'stereo5': expected a rig of 2 cameras, found 1");
  EXPECT_EQ(message("free_rotation", general_rig(1)),
            "rig model 'free_rotation': expected a rig of at least 2 cameras, found 1");
  RigModelOptions o;
  o.pan_lambda = 1.5;
  EXPECT_EQ(message("stereo3", kitti_like_rig(), o),
            "rig model 'stereo3': pan_lambda: expected a number in [0, 1], found 1.5");
  EXPECT_EQ(make_rig_model("free_rotation", general_rig(3))->num_params(), 6);
  EXPECT_EQ(make_rig_model("free_rotation", general_rig(3))->param_names()[3], "cam2_rx");
}

}  // namespace
}  // namespace flexvo
