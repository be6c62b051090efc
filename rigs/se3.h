// SE(3)/SO(3) on Eigen. Tangent vectors are [v; w] (translation first); perturbations are
// left-multiplied: T <- exp(delta) * T.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace flexvo {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

Eigen::Matrix3d hat(const Eigen::Vector3d& w);
Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w);
Eigen::Vector3d so3_log(const Eigen::Matrix3d& R);  // valid up to and including angle pi
Eigen::Isometry3d se3_exp(const Vec6& xi);
Vec6 se3_log(const Eigen::Isometry3d& T);
// Adjoint: exp(Ad(T) xi) = T exp(xi) T^-1.
Mat6 se3_adjoint(const Eigen::Isometry3d& T);
// Left Jacobian of SO(3) and its inverse.
Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& w);
Eigen::Matrix3d so3_left_jacobian_inv(const Eigen::Vector3d& w);
// Left Jacobian of SE(3): exp(xi + d) ~= exp(Jl(xi) d) exp(xi).
Mat6 se3_left_jacobian(const Vec6& xi);
Mat6 se3_left_jacobian_inv(const Vec6& xi);
// Re-orthonormalises the rotation part (after many compositions).
Eigen::Isometry3d normalized(const Eigen::Isometry3d& T);

}  // namespace flexvo
