// The rig models of §3.3 (rigid, stereo5, stereo3 with the pan correction of eqs. 8-10,
// free_rotation) and the pair Jacobian of eq. 7. Conventions: see rigs/rig_model.h.
#include "rigs/rig_model.h"

#include <cassert>
#include <cmath>
#include <optional>
#include <sstream>

#include "rigs/se3.h"
#include "runtime/error.h"

namespace flexvo {

Eigen::Matrix3d camera_body_rotation(double roll, double pan, double tilt) {
  return (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::VectorXd RigModel::pan_direction() const {
  const std::vector<std::string> names = param_names();
  for (size_t p = 0; p < names.size(); ++p)
    if (names[p] == "pan") return Eigen::VectorXd::Unit(num_params(), static_cast<Eigen::Index>(p));
  return {};
}

namespace {

// R(roll, pan, tilt) = camera_body_rotation(...)^T, the factor that multiplies cam_from_rig.
// Returns R and, in *dw, the left-perturbation rotation columns d w / d(roll, pan, tilt):
// R(a + d) ~= exp(hat(dw * d)) R(a). Derivation: with B = Rz Ry Rx and R = B^T, a change
// dB = hat(u) B gives dR R^T = -hat(B^T u); u is ez, Rz ey, Rz Ry ex for roll, pan, tilt.
Eigen::Matrix3d euler_factor(double roll, double pan, double tilt, Eigen::Matrix3d* dw) {
  const Eigen::Matrix3d rx = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (dw) {
    dw->col(0) = -(rx.transpose() * ry.transpose() * Eigen::Vector3d::UnitZ());
    dw->col(1) = -(rx.transpose() * Eigen::Vector3d::UnitY());
    dw->col(2) = -Eigen::Vector3d::UnitX();
  }
  return (rz * ry * rx).transpose();
}

Eigen::Isometry3d rotate_about_centre(const Eigen::Matrix3d& R, const Eigen::Isometry3d& pose) {
  Eigen::Isometry3d out = pose;
  out.linear() = R * pose.linear();
  out.translation() = R * pose.translation();
  return out;
}

class RigModelBase : public RigModel {
 public:
  explicit RigModelBase(const Rig& rig) {
    cam_from_rig_rest_.reserve(rig.cameras.size());
    for (int c = 0; c < rig.num_cameras(); ++c) cam_from_rig_rest_.push_back(rig.cam_from_rig(c));
  }

 protected:
  // The axis (in camera c's rest frame) about which turning camera c's body toes it in towards
  // camera `other`: z x d, d the unit direction to the other centre orthogonal to the optical
  // axis z (a body turn w moves z by w x z). Nothing for cameras one behind the other.
  std::optional<Eigen::Vector3d> toe_in_axis(int c, int other) const {
    const Eigen::Isometry3d c_from_other =
        cam_from_rig_rest_[c] * cam_from_rig_rest_[other].inverse();
    Eigen::Vector3d d = c_from_other.translation();  // the other centre in camera c's frame
    d.z() = 0.0;
    if (!(d.norm() > 1e-9)) return std::nullopt;
    return Eigen::Vector3d(Eigen::Vector3d::UnitZ().cross(d.normalized()));
  }
  void check(int cam, const Eigen::VectorXd& theta) const {
    assert(cam >= 0 && cam < static_cast<int>(cam_from_rig_rest_.size()));
    assert(theta.size() == num_params());
    (void)cam;
    (void)theta;
  }
  std::vector<Eigen::Isometry3d> cam_from_rig_rest_;
};

class RigidModel final : public RigModelBase {
 public:
  using RigModelBase::RigModelBase;
  std::string name() const override { return "rigid"; }
  int num_params() const override { return 0; }
  std::vector<std::string> param_names() const override { return {}; }
  Eigen::Isometry3d cam_from_rig(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    return cam_from_rig_rest_[cam];
  }
  Mat6X dxi_dtheta(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    return Mat6X::Zero(6, 0);
  }
};

class Stereo5Model final : public RigModelBase {
 public:
  using RigModelBase::RigModelBase;
  std::string name() const override { return "stereo5"; }
  int num_params() const override { return 5; }
  std::vector<std::string> param_names() const override {
    return {"cam0_roll", "cam0_pan", "cam1_roll", "cam1_pan", "tilt"};
  }
  Eigen::Isometry3d cam_from_rig(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    const Eigen::Matrix3d R = euler_factor(theta[2 * cam], theta[2 * cam + 1], theta[4], nullptr);
    return rotate_about_centre(R, cam_from_rig_rest_[cam]);
  }
  Mat6X dxi_dtheta(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    Eigen::Matrix3d dw;
    euler_factor(theta[2 * cam], theta[2 * cam + 1], theta[4], &dw);
    // Rotations about the camera centre: the translation part of the perturbation is zero.
    Mat6X J = Mat6X::Zero(6, 5);
    J.block<3, 1>(3, 2 * cam) = dw.col(0);
    J.block<3, 1>(3, 2 * cam + 1) = dw.col(1);
    J.block<3, 1>(3, 4) = dw.col(2);
    return J;
  }
  // A pan turns camera c about its y axis: a toe-in where toe_in_axis is +-y.
  Eigen::VectorXd pan_direction() const override {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(5);
    for (int c = 0; c < 2; ++c) {
      const auto axis = toe_in_axis(c, 1 - c);
      if (!axis || !(std::abs(axis->y()) > 0.99)) return {};  // the baseline is not along x
      v[2 * c + 1] = 0.5 * axis->y();
    }
    return v;
  }
};

class Stereo3Model final : public RigModelBase {
 public:
  Stereo3Model(const Rig& rig, double lambda) : RigModelBase(rig), lambda_(lambda) {}
  std::string name() const override { return "stereo3"; }
  int num_params() const override { return 3; }
  std::vector<std::string> param_names() const override { return {"roll", "pan", "tilt"}; }
  Eigen::Isometry3d cam_from_rig(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    const double h = half_sign(cam);
    const Eigen::Matrix3d R = euler_factor(h * theta[0], h * theta[1], h * theta[2], nullptr);
    return rotate_about_centre(R, cam_from_rig_rest_[cam]);
  }
  Mat6X dxi_dtheta(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    const double h = half_sign(cam);
    Eigen::Matrix3d dw;
    euler_factor(h * theta[0], h * theta[1], h * theta[2], &dw);
    Mat6X J = Mat6X::Zero(6, 3);
    J.bottomRows<3>() = h * dw;
    return J;
  }
  void post_step(Eigen::VectorXd& theta) override {
    assert(theta.size() == 3);
    // Eqs. 8-10 with pan_init = 0 (the calibration): the low-passed pan is what drifts.
    pan_avg_ = (1.0 - lambda_) * pan_avg_ + lambda_ * theta[1];
    theta[1] -= pan_avg_ - kPanInit;
  }

 private:
  static constexpr double kPanInit = 0.0;
  static double half_sign(int cam) { return cam == 0 ? 0.5 : -0.5; }
  double lambda_;
  double pan_avg_ = kPanInit;
};

class FreeRotationModel final : public RigModelBase {
 public:
  using RigModelBase::RigModelBase;
  std::string name() const override { return "free_rotation"; }
  int num_params() const override { return 3 * (static_cast<int>(cam_from_rig_rest_.size()) - 1); }
  std::vector<std::string> param_names() const override {
    std::vector<std::string> names;
    for (size_t c = 1; c < cam_from_rig_rest_.size(); ++c)
      for (const char* axis : {"rx", "ry", "rz"})
        names.push_back("cam" + std::to_string(c) + "_" + axis);
    return names;
  }
  Eigen::Isometry3d cam_from_rig(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    if (cam == 0) return cam_from_rig_rest_[0];
    const Eigen::Vector3d w = theta.segment<3>(3 * (cam - 1));
    return rotate_about_centre(so3_exp(-w), cam_from_rig_rest_[cam]);
  }
  Mat6X dxi_dtheta(int cam, const Eigen::VectorXd& theta) const override {
    check(cam, theta);
    Mat6X J = Mat6X::Zero(6, num_params());
    if (cam == 0) return J;
    const Eigen::Vector3d w = theta.segment<3>(3 * (cam - 1));
    // exp(-(w + d)) ~= exp(-Jl(-w) d) exp(-w).
    J.block<3, 3>(3, 3 * (cam - 1)) = -so3_left_jacobian(-w);
    return J;
  }
  // Camera 1's body turn w (its rotation vector, in its rest frame) along its toe-in axis.
  Eigen::VectorXd pan_direction() const override {
    if (cam_from_rig_rest_.size() != 2) return {};
    const auto axis = toe_in_axis(1, 0);
    if (!axis) return {};
    return Eigen::VectorXd(*axis);
  }
};

}  // namespace

const std::vector<std::string>& rig_model_names() {
  static const std::vector<std::string> names = {"rigid", "stereo5", "stereo3", "free_rotation"};
  return names;
}

std::string rig_model_names_text() {
  std::string text;
  for (const auto& name : rig_model_names()) text += (text.empty() ? "" : ", ") + name;
  return text;
}

std::unique_ptr<RigModel> make_rig_model(const std::string& name, const Rig& rig,
                                         const RigModelOptions& options) {
  const int n = rig.num_cameras();
  if (n < 1) throw Error("rig model '" + name + "': the rig has no cameras");
  if (name == "rigid") return std::make_unique<RigidModel>(rig);
  if (name == "stereo5" || name == "stereo3") {
    if (n != 2) {
      throw Error("rig model '" + name + "': expected a rig of 2 cameras, found " +
                  std::to_string(n));
    }
    if (name == "stereo5") return std::make_unique<Stereo5Model>(rig);
    if (!(options.pan_lambda >= 0.0 && options.pan_lambda <= 1.0)) {
      std::ostringstream s;
      s << "rig model 'stereo3': pan_lambda: expected a number in [0, 1], found "
        << options.pan_lambda;
      throw Error(s.str());
    }
    return std::make_unique<Stereo3Model>(rig, options.pan_lambda);
  }
  if (name == "free_rotation") {
    if (n < 2) {
      throw Error("rig model 'free_rotation': expected a rig of at least 2 cameras, found " +
                  std::to_string(n));
    }
    return std::make_unique<FreeRotationModel>(rig);
  }
  throw Error("rig model: expected one of " + rig_model_names_text() + ", found '" + name + "'");
}

Mat6X pair_jacobian(const RigModel& model, int cam_i, const Eigen::VectorXd& theta_i, int cam_j,
                    const Eigen::VectorXd& theta_j, const Eigen::Isometry3d& rigj_from_rigi) {
  // camj_from_cami = C_j Z C_i^-1. A left perturbation of Z moves it by Ad(C_j) d zeta (the
  // keyframe side C_i^-1 is fixed and drops out); a change of theta_j moves C_j on the left by
  // dxi_dtheta(cam_j), which is directly a left perturbation of the product.
  (void)cam_i;
  (void)theta_i;
  (void)rigj_from_rigi;
  const int k = model.num_params();
  Mat6X A(6, 6 + k);
  A.leftCols<6>() = se3_adjoint(model.cam_from_rig(cam_j, theta_j));
  if (k > 0) A.rightCols(k) = model.dxi_dtheta(cam_j, theta_j);
  return A;
}

}  // namespace flexvo
