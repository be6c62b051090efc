// SE(3)/SO(3) exponential, logarithm, adjoint and left Jacobians (tangent [v; w], left
// perturbations). Closed forms switch to Taylor series where they would cancel catastrophically.
#include "rigs/se3.h"

#include <Eigen/SVD>
#include <cmath>

namespace flexvo {
namespace {

// Below this angle the closed-form coefficients with (theta - sin theta)-type numerators lose
// digits; their series truncated after the theta^4 term are exact to double precision there.
constexpr double kSeriesAngle = 0.05;

// (theta - sin theta) / theta^3
double coeff_c(double theta) {
  if (theta < kSeriesAngle) {
    const double t2 = theta * theta;
    return 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  }
  return (theta - std::sin(theta)) / (theta * theta * theta);
}

// (1 - cos theta) / theta^2, written with sin^2 to avoid the cancellation in 1 - cos.
double coeff_b(double theta) {
  if (theta < 1e-8) return 0.5;
  const double s = std::sin(0.5 * theta) / theta;
  return 2.0 * s * s;
}

}  // namespace

Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = hat(w);
  // sin(theta)/theta; its series is exact for tiny angles.
  const double a = theta < 1e-4 ? 1.0 - theta * theta / 6.0 : std::sin(theta) / theta;
  return Eigen::Matrix3d::Identity() + a * W + coeff_b(theta) * W * W;
}

Eigen::Vector3d so3_log(const Eigen::Matrix3d& R) {
  // vee(R - R^T) = 2 sin(theta) n; trace(R) = 1 + 2 cos(theta).
  const Eigen::Vector3d s(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double sin2 = s.norm();         // 2 sin(theta)
  const double cos2 = R.trace() - 1.0;  // 2 cos(theta)
  const double theta = std::atan2(sin2, cos2);
  if (theta < 1e-4) {
    // theta / sin(theta) ~ 1 + theta^2 / 6.
    return 0.5 * (1.0 + theta * theta / 6.0) * s;
  }
  if (theta < M_PI - 1e-3) return (0.5 * theta / std::sin(theta)) * s;
  // Near pi the skew part vanishes; the axis comes from the symmetric part
  // (R + R^T)/2 - cos(theta) I = (1 - cos(theta)) n n^T, its sign from the skew part.
  const double c = 0.5 * cos2;
  const Eigen::Matrix3d S = 0.5 * (R + R.transpose()) - c * Eigen::Matrix3d::Identity();
  int k = 0;
  S.diagonal().maxCoeff(&k);
  Eigen::Vector3d n = S.col(k) / std::sqrt(std::max(S(k, k), 1e-300));
  n.normalize();
  if (n.dot(s) < 0.0) n = -n;
  return theta * n;
}

Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = hat(w);
  return Eigen::Matrix3d::Identity() + coeff_b(theta) * W + coeff_c(theta) * W * W;
}

Eigen::Matrix3d so3_left_jacobian_inv(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d W = hat(w);
  double d;  // 1/theta^2 - (1 + cos theta) / (2 theta sin theta)
  if (theta < kSeriesAngle) {
    const double t2 = theta * theta;
    d = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  } else {
    // (1 + cos)/sin = cot(theta/2) stays finite at theta = pi.
    const double half = 0.5 * theta;
    d = 1.0 / (theta * theta) - std::cos(half) / (2.0 * theta * std::sin(half));
  }
  return Eigen::Matrix3d::Identity() - 0.5 * W + d * W * W;
}

Eigen::Isometry3d se3_exp(const Vec6& xi) {
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d w = xi.tail<3>();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = so3_exp(w);
  T.translation() = so3_left_jacobian(w) * v;
  return T;
}

Vec6 se3_log(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d w = so3_log(T.linear());
  Vec6 xi;
  xi.head<3>() = so3_left_jacobian_inv(w) * T.translation();
  xi.tail<3>() = w;
  return xi;
}

Mat6 se3_adjoint(const Eigen::Isometry3d& T) {
  Mat6 ad = Mat6::Zero();
  const Eigen::Matrix3d R = T.linear();
  ad.topLeftCorner<3, 3>() = R;
  ad.topRightCorner<3, 3>() = hat(T.translation()) * R;
  ad.bottomRightCorner<3, 3>() = R;
  return ad;
}

namespace {

// The coupling block Q(v, w) of the SE(3) left Jacobian (Barfoot, "State Estimation for
// Robotics", eq. 7.86), with series for the coefficients at small angles.
Eigen::Matrix3d se3_q(const Eigen::Vector3d& v, const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d V = hat(v);
  const Eigen::Matrix3d W = hat(w);
  double c1, c2, c3;
  if (theta < kSeriesAngle) {
    const double t2 = theta * theta;
    c1 = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
    c2 = 1.0 / 24.0 - t2 / 720.0 + t2 * t2 / 40320.0;
    c3 = 1.0 / 120.0 - t2 / 2520.0 + t2 * t2 / 120960.0;
  } else {
    const double s = std::sin(theta), c = std::cos(theta);
    const double t2 = theta * theta;
    c1 = (theta - s) / (t2 * theta);
    c2 = (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2);
    c3 = (2.0 * theta - 3.0 * s + theta * c) / (2.0 * t2 * t2 * theta);
  }
  const Eigen::Matrix3d WV = W * V, VW = V * W, WVW = W * V * W;
  return 0.5 * V + c1 * (WV + VW + WVW) + c2 * (W * WV + VW * W - 3.0 * WVW) +
         c3 * (WVW * W + W * WVW);
}

}  // namespace

Mat6 se3_left_jacobian(const Vec6& xi) {
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d w = xi.tail<3>();
  const Eigen::Matrix3d J = so3_left_jacobian(w);
  Mat6 out = Mat6::Zero();
  out.topLeftCorner<3, 3>() = J;
  out.bottomRightCorner<3, 3>() = J;
  out.topRightCorner<3, 3>() = se3_q(v, w);
  return out;
}

Mat6 se3_left_jacobian_inv(const Vec6& xi) {
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d w = xi.tail<3>();
  const Eigen::Matrix3d Ji = so3_left_jacobian_inv(w);
  Mat6 out = Mat6::Zero();
  out.topLeftCorner<3, 3>() = Ji;
  out.bottomRightCorner<3, 3>() = Ji;
  out.topRightCorner<3, 3>() = -Ji * se3_q(v, w) * Ji;
  return out;
}

Eigen::Isometry3d normalized(const Eigen::Isometry3d& T) {
  // The closest rotation in the Frobenius norm: U V^T of the SVD, with the sign fixed so that
  // det = +1.
  const Eigen::Matrix3d M = T.linear();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d Vt = svd.matrixV().transpose();
  if ((U * Vt).determinant() < 0.0) U.col(2) = -U.col(2);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = U * Vt;
  out.translation() = T.translation();
  return out;
}

}  // namespace flexvo
