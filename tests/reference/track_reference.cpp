// CPU reference of the tracking residuals and reductions (double precision).
#include "reference/track_reference.h"

#include <cmath>

#include "rigs/se3.h"
#include "vo/tracker_system.h"

namespace flexvo::reference {

TrackImage bilinear_image(const float* intensity, const float* gradient, int width, int height) {
  TrackImage im;
  im.width = width;
  im.height = height;
  im.sample = [=](double u, double v, double* I, Eigen::Vector2d* g) {
    const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
    const double ax = u - x0, ay = v - y0;
    const double w[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
    const size_t idx[4] = {size_t(y0) * width + x0, size_t(y0) * width + x0 + 1,
                           size_t(y0 + 1) * width + x0, size_t(y0 + 1) * width + x0 + 1};
    *I = 0;
    g->setZero();
    for (int i = 0; i < 4; ++i) {
      *I += w[i] * intensity[idx[i]];
      *g += w[i] * Eigen::Vector2d(gradient[2 * idx[i]], gradient[2 * idx[i] + 1]);
    }
  };
  return im;
}

double huber_rho(double r, double k) {
  const double a = std::abs(r);
  return a <= k ? 0.5 * r * r : k * a - 0.5 * k * k;
}

TrackResidual track_residual(const TrackPoint& p, const Eigen::Isometry3d& camj_from_cami,
                             const TrackCamera& cam, const TrackImage& image, double gain,
                             double bias, double huber, double noise_var) {
  TrackResidual out;
  const Eigen::Vector3d X_i = Eigen::Vector3d(p.xn, p.yn, 1.0) / p.inv_depth;
  const Eigen::Vector3d X_j = camj_from_cami * X_i;
  if (!(X_j.z() > 0)) return out;
  const double x = X_j.x() / X_j.z(), y = X_j.y() / X_j.z();
  out.inv_depth_j = 1.0 / X_j.z();
  out.u = cam.fx * x + cam.cx;
  out.v = cam.fy * y + cam.cy;
  if (!(out.u >= 1 && out.v >= 1 && out.u < image.width - 2 && out.v < image.height - 2))
    return out;
  out.valid = true;
  double I = 0;
  Eigen::Vector2d g;
  image.sample(out.u, out.v, &I, &g);
  out.r = I - (gain * p.intensity + bias);
  // Chain rule: d r / d pixel (the gradient) * d pixel / d X_j * d X_j / d xi with
  // d X_j / d xi = [I, -hat(X_j)] for the left perturbation [v; w].
  Eigen::Matrix<double, 2, 3> dpix_dX;
  dpix_dX << cam.fx / X_j.z(), 0, -cam.fx * X_j.x() / (X_j.z() * X_j.z()), 0, cam.fy / X_j.z(),
      -cam.fy * X_j.y() / (X_j.z() * X_j.z());
  if (noise_var > 0 && p.inv_depth_var > 0) {
    // d X_i / d inv_depth = -(xn, yn, 1) / inv_depth^2, rotated into camera j.
    const Eigen::Vector3d dX_dd =
        camj_from_cami.linear() * (-Eigen::Vector3d(p.xn, p.yn, 1.0) / (p.inv_depth * p.inv_depth));
    const double drdd = g.dot(dpix_dX * dX_dd);
    out.f = noise_var / (noise_var + drdd * drdd * p.inv_depth_var);
  }
  out.w = out.f * (std::abs(out.r) <= huber ? 1.0 : huber / std::abs(out.r));
  Eigen::Matrix<double, 3, 6> dX_dxi;
  dX_dxi.leftCols<3>().setIdentity();
  dX_dxi.rightCols<3>() = -hat(X_j);
  out.J = (g.transpose() * dpix_dX * dX_dxi).transpose();
  return out;
}

PairSums track_pair_sums(const std::vector<TrackPoint>& points,
                         const Eigen::Isometry3d& camj_from_cami, const TrackCamera& cam,
                         const TrackImage& image, double gain, double bias, double huber,
                         bool brightness, double noise_var) {
  PairSums s;
  s.fill(0.0);
  for (const auto& p : points) {
    const TrackResidual res =
        track_residual(p, camj_from_cami, cam, image, gain, bias, huber, noise_var);
    if (!res.valid) continue;
    const Vec6& J = res.J;
    const double w = res.w, r = res.r;
    int n = TRACK_SUM_H;
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) s[n++] += J(i) * w * J(j);
    for (int i = 0; i < 6; ++i) s[TRACK_SUM_G + i] += J(i) * w * r;
    s[TRACK_SUM_ENERGY] += 2.0 * res.f * huber_rho(r, huber);
    s[TRACK_SUM_COUNT] += 1;
    if (brightness) {
      const Eigen::Vector2d jab(-p.intensity, -1.0);
      for (int i = 0; i < 6; ++i) {
        s[TRACK_SUM_H_POSE_AB + 2 * i] += J(i) * w * jab(0);
        s[TRACK_SUM_H_POSE_AB + 2 * i + 1] += J(i) * w * jab(1);
      }
      s[TRACK_SUM_H_AB] += jab(0) * w * jab(0);
      s[TRACK_SUM_H_AB + 1] += jab(0) * w * jab(1);
      s[TRACK_SUM_H_AB + 2] += jab(1) * w * jab(1);
      s[TRACK_SUM_G_AB] += jab(0) * w * r;
      s[TRACK_SUM_G_AB + 1] += jab(1) * w * r;
    }
  }
  return s;
}

namespace {
Eigen::Isometry3d pair_pose(const TrackProblem& pb, const TrackState& st, const CameraPair& pr) {
  return pb.model->cam_from_rig(pr.frame_cam, st.theta) * st.rigf_from_rigk *
         pb.model->cam_from_rig(pr.key_cam, pb.theta_kf).inverse();
}
}  // namespace

double track_energy(const TrackProblem& pb, const TrackState& st) {
  double e = 0;
  for (size_t p = 0; p < pb.pairs.size(); ++p) {
    const auto& pr = pb.pairs[p];
    const Eigen::Isometry3d T = pair_pose(pb, st, pr);
    const double a = pb.brightness ? st.brightness[p].x() : 1.0;
    const double b = pb.brightness ? st.brightness[p].y() : 0.0;
    for (const auto& pt : pb.points[pr.key_cam]) {
      const TrackResidual res = track_residual(pt, T, pb.cameras[pr.frame_cam],
                                               pb.images[pr.frame_cam], a, b, pb.huber,
                                               pb.noise_var);
      if (res.valid) e += res.f * huber_rho(res.r, pb.huber);
    }
  }
  return e;
}

void track_system(const TrackProblem& pb, const TrackState& st, Eigen::MatrixXd& H,
                  Eigen::VectorXd& g) {
  const int k = pb.model->num_params();
  const int np = static_cast<int>(pb.pairs.size());
  const int n = 6 + k + (pb.brightness ? 2 * np : 0);
  H = Eigen::MatrixXd::Zero(n, n);
  g = Eigen::VectorXd::Zero(n);
  for (int p = 0; p < np; ++p) {
    const auto& pr = pb.pairs[p];
    const double a = pb.brightness ? st.brightness[p].x() : 1.0;
    const double b = pb.brightness ? st.brightness[p].y() : 0.0;
    const PairSums sums =
        track_pair_sums(pb.points[pr.key_cam], pair_pose(pb, st, pr), pb.cameras[pr.frame_cam],
                        pb.images[pr.frame_cam], a, b, pb.huber, pb.brightness, pb.noise_var);
    const Mat6X A = pair_jacobian(*pb.model, pr.key_cam, pb.theta_kf, pr.frame_cam, st.theta,
                                  st.rigf_from_rigk);
    add_pair_system(unpack_pair_sums(sums, pb.brightness), A, pb.brightness ? 6 + k + 2 * p : -1,
                    H, g);
  }
}

TrackState track_state_plus(const TrackProblem& pb, const TrackState& st,
                            const Eigen::VectorXd& delta) {
  const int k = pb.model->num_params();
  TrackState out = st;
  out.rigf_from_rigk = se3_exp(delta.head<6>()) * st.rigf_from_rigk;
  if (k > 0) out.theta += delta.segment(6, k);
  if (pb.brightness)
    for (size_t p = 0; p < pb.pairs.size(); ++p)
      out.brightness[p] += delta.segment<2>(6 + k + 2 * p);
  return out;
}

}  // namespace flexvo::reference
