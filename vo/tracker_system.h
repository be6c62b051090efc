// Host side of eqs. 6-7: unpacks one pair's reduced sums (track_layouts.h) into its 6x6 pose
// system (+ brightness blocks) and maps it with the pair Jacobian A into the full system over
// [zeta (6); theta_j (k); (a, b) per pair].
#pragma once

#include <Eigen/Core>

#include "rigs/rig_model.h"
#include "vo/tracker_kernels.h"

namespace flexvo {

struct PairSystem {
  Mat6 H = Mat6::Zero();  // J^T W J of the camj_from_cami perturbation
  Vec6 g = Vec6::Zero();  // J^T W r
  Eigen::Matrix<double, 6, 2> H_pose_ab = Eigen::Matrix<double, 6, 2>::Zero();
  Eigen::Matrix2d H_ab = Eigen::Matrix2d::Zero();
  Eigen::Vector2d g_ab = Eigen::Vector2d::Zero();
  double energy = 0;  // sum of 2 rho_huber(r)
  double count = 0;   // valid points
};

PairSystem unpack_pair_sums(const PairSums& sums, bool brightness);

// H += A^T H_pair A, g += A^T g_pair over the first 6 + k unknowns; with ab_index >= 0 the
// pair's (a, b) sit at columns ab_index, ab_index + 1 and their blocks are added too.
void add_pair_system(const PairSystem& pair, const Mat6X& A, int ab_index, Eigen::MatrixXd& H,
                     Eigen::VectorXd& g);

}  // namespace flexvo
