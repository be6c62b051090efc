// SE(3)/SO(3): exp/log round trips, adjoint identity and every left Jacobian against central
// differences, at random points, near zero and near pi.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rigs/se3.h"
#include "support/test_support.h"

namespace flexvo {
namespace {

Eigen::Vector3d axis_angle(std::mt19937& rng, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d a(n(rng), n(rng), n(rng));
  return a.normalized() * angle;
}

Vec6 random_xi(std::mt19937& rng, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec6 xi;
  xi << n(rng), n(rng), n(rng), axis_angle(rng, angle);
  return xi;
}

const double kAngles[] = {0.0, 1e-10, 1e-7, 1e-4,        0.01,        0.0499,     0.0501,
                          0.3, 1.5,   3.0,  M_PI - 1e-3, M_PI - 1e-6, M_PI - 1e-9};

TEST(Se3, So3ExpMatchesAngleAxis) {
  std::mt19937 rng(1);
  for (double a : kAngles) {
    const Eigen::Vector3d w = axis_angle(rng, a);
    const Eigen::Matrix3d ref = a == 0.0 ? Eigen::Matrix3d::Identity()
                                         : Eigen::AngleAxisd(a, w.normalized()).toRotationMatrix();
    EXPECT_LT((so3_exp(w) - ref).cwiseAbs().maxCoeff(), 1e-14) << "angle " << a;
  }
}

TEST(Se3, So3LogInvertsExpUpToPi) {
  std::mt19937 rng(2);
  for (double a : kAngles) {
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d w = axis_angle(rng, a);
      const Eigen::Vector3d back = so3_log(so3_exp(w));
      // Near pi, R is the same for w and -w only at exactly pi; below it the log is unique.
      EXPECT_LT((back - w).norm(), 1e-9 + 1e-12 / std::max(M_PI - a, 1e-9)) << "angle " << a;
    }
  }
  // Exactly pi: either sign of the axis is correct.
  const Eigen::Vector3d w = Eigen::Vector3d(1, 2, -2).normalized() * M_PI;
  const Eigen::Vector3d back = so3_log(so3_exp(w));
  EXPECT_NEAR(back.norm(), M_PI, 1e-12);
  EXPECT_LT((so3_exp(back) - so3_exp(w)).norm(), 1e-12);
}

TEST(Se3, ExpLogRoundTrip) {
  std::mt19937 rng(3);
  for (double a : kAngles) {
    if (a > M_PI - 1e-5) continue;  // translation part needs Jl^-1, finite but ill-conditioned
    for (int k = 0; k < 10; ++k) {
      const Vec6 xi = random_xi(rng, a);
      EXPECT_LT((se3_log(se3_exp(xi)) - xi).norm(), 1e-9) << "angle " << a;
    }
  }
}

TEST(Se3, AdjointConjugates) {
  std::mt19937 rng(4);
  for (int k = 0; k < 20; ++k) {
    const Eigen::Isometry3d T = se3_exp(random_xi(rng, 2.0));
    const Vec6 xi = random_xi(rng, 0.7);
    const Eigen::Matrix4d lhs = se3_exp(se3_adjoint(T) * xi).matrix();
    const Eigen::Matrix4d rhs = (T * se3_exp(xi) * T.inverse()).matrix();
    EXPECT_LT((lhs - rhs).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// The left Jacobian is d/dd log(exp(x + d) exp(x)^-1) at d = 0: these are that map's values
// about x, for central differences.
test::VectorFunction so3_left_map(const Eigen::Vector3d& w) {
  const Eigen::Matrix3d Ri = so3_exp(w).transpose();
  return [Ri](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return so3_log(so3_exp(Eigen::Vector3d(v)) * Ri);
  };
}

test::VectorFunction se3_left_map(const Vec6& xi) {
  const Eigen::Isometry3d Ti = se3_exp(xi).inverse();
  return
      [Ti](const Eigen::VectorXd& v) -> Eigen::VectorXd { return se3_log(se3_exp(Vec6(v)) * Ti); };
}

TEST(Se3, So3LeftJacobianMatchesNumeric) {
  std::mt19937 rng(5);
  for (double a : kAngles) {
    if (a > M_PI - 1e-5) a = M_PI - 1e-5;  // keep w +- h below pi for the difference quotient
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector3d w = axis_angle(rng, a);
      const Eigen::Matrix3d J = so3_left_jacobian(w);
      EXPECT_TRUE(test::jacobian_matches(J, so3_left_map(w), w, 1e-6, 1e-6)) << "angle " << a;
      EXPECT_LT((so3_left_jacobian_inv(w) * J - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
                1e-10)
          << "angle " << a;
    }
  }
}

TEST(Se3, Se3LeftJacobianMatchesNumeric) {
  std::mt19937 rng(6);
  for (double a : kAngles) {
    if (a > 3.0) a = 3.0;  // Jl^-1 inside se3_log grows like 1/(pi - a); keep the quotient sharp
    for (int k = 0; k < 5; ++k) {
      const Vec6 xi = random_xi(rng, a);
      const Mat6 J = se3_left_jacobian(xi);
      EXPECT_TRUE(test::jacobian_matches(J, se3_left_map(xi), xi, 1e-6, 2e-6)) << "angle " << a;
      EXPECT_LT((se3_left_jacobian_inv(xi) * J - Mat6::Identity()).cwiseAbs().maxCoeff(), 1e-10)
          << "angle " << a;
    }
  }
}

TEST(Se3, SeriesAndClosedFormAgreeAtTheSwitch) {
  // Coefficients switch from series to closed form at 0.05 rad: both sides must agree (the
  // 2e-12 rad step itself moves J by about 1e-12).
  std::mt19937 rng(7);
  const Vec6 xi = random_xi(rng, 1.0);
  Vec6 lo = xi, hi = xi;
  lo.tail<3>() = xi.tail<3>().normalized() * (0.05 - 1e-12);
  hi.tail<3>() = xi.tail<3>().normalized() * (0.05 + 1e-12);
  EXPECT_LT((se3_left_jacobian(lo) - se3_left_jacobian(hi)).cwiseAbs().maxCoeff(), 1e-11);
  EXPECT_LT((se3_left_jacobian_inv(lo) - se3_left_jacobian_inv(hi)).cwiseAbs().maxCoeff(), 1e-11);
}

TEST(Se3, NormalizedRestoresOrthonormality) {
  std::mt19937 rng(8);
  Eigen::Isometry3d T = se3_exp(random_xi(rng, 1.0));
  const Eigen::Isometry3d clean = T;
  T.linear() += 1e-5 * Eigen::Matrix3d::Random();
  const Eigen::Isometry3d n = normalized(T);
  const Eigen::Matrix3d R = n.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  EXPECT_LT((R - clean.linear()).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_EQ(n.translation(), T.translation());
}

}  // namespace
}  // namespace flexvo
