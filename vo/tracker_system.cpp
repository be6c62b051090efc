// Unpacking of the reduced layouts and the eq. 7 mapping into the full LM system.
#include "vo/tracker_system.h"

#include <cassert>

namespace flexvo {

PairSystem unpack_pair_sums(const PairSums& s, bool brightness) {
  PairSystem p;
  int n = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) {
      p.H(i, j) = s[n];
      p.H(j, i) = s[n];
      ++n;
    }
  for (int i = 0; i < 6; ++i) p.g(i) = s[21 + i];
  p.energy = s[27];
  p.count = s[28];
  if (brightness) {
    for (int i = 0; i < 6; ++i) {
      p.H_pose_ab(i, 0) = s[29 + 2 * i];
      p.H_pose_ab(i, 1) = s[30 + 2 * i];
    }
    p.H_ab << s[41], s[42], s[42], s[43];
    p.g_ab << s[44], s[45];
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
