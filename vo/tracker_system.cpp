// Unpacking of the reduced layouts and the eq. 7 mapping into the full LM system.
#include "vo/tracker_system.h"

#include <cassert>

namespace flexvo {

PairSystem unpack_pair_sums(const PairSums& s, bool brightness) {
  PairSystem p;
  int n = TRACK_SUM_H;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) {
      p.H(i, j) = s[n];
      p.H(j, i) = s[n];
      ++n;
    }
  for (int i = 0; i < 6; ++i) p.g(i) = s[TRACK_SUM_G + i];
  p.energy = s[TRACK_SUM_ENERGY];
  p.count = s[TRACK_SUM_COUNT];
  if (brightness) {
    for (int i = 0; i < 6; ++i) {
      p.H_pose_ab(i, 0) = s[TRACK_SUM_H_POSE_AB + 2 * i];
      p.H_pose_ab(i, 1) = s[TRACK_SUM_H_POSE_AB + 2 * i + 1];
    }
    p.H_ab << s[TRACK_SUM_H_AB], s[TRACK_SUM_H_AB + 1], s[TRACK_SUM_H_AB + 1],
        s[TRACK_SUM_H_AB + 2];
    p.g_ab << s[TRACK_SUM_G_AB], s[TRACK_SUM_G_AB + 1];
  }
  return p;
}

void add_pair_system(const PairSystem& pair, const Mat6X& A, int ab_index, Eigen::MatrixXd& H,
                     Eigen::VectorXd& g) {
  const int m = static_cast<int>(A.cols());
  assert(H.rows() >= m && g.size() >= m);
  H.topLeftCorner(m, m) += A.transpose() * pair.H * A;
  g.head(m) += A.transpose() * pair.g;
  if (ab_index >= 0) {
    const Eigen::MatrixXd cross = A.transpose() * pair.H_pose_ab;  // m x 2
    H.block(0, ab_index, m, 2) += cross;
    H.block(ab_index, 0, 2, m) += cross.transpose();
    H.block<2, 2>(ab_index, ab_index) += pair.H_ab;
    g.segment<2>(ab_index) += pair.g_ab;
  }
}

}  // namespace flexvo
