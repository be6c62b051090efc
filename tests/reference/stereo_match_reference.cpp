// The CPU reference of stereo_match.comp (the first-frame calibration's patch matcher), in
// double precision and written for clarity; StereoMatch.KernelMatchesReference compares them.
#include "reference/stereo_match_reference.h"

#include <algorithm>
#include <cmath>

#include "vo/keyframe_points.h"

namespace flexvo::reference {
namespace {

struct HostImage {
  int w = 0, h = 0;
  std::vector<float> v;
  float at(int x, int y) const { return v[size_t(y) * w + x]; }
  float bilinear(double x, double y) const {
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    const float* r0 = &v[size_t(y0) * w + x0];
    const float* r1 = r0 + w;
    return float((1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]));
  }
};

HostImage host_level0(const GpuFrame& frame, int cam) {
  const HostPyramid p = download_pyramid(frame.pyramid(cam));
  HostImage im;
  im.w = int(p.sizes[0].width);
  im.h = int(p.sizes[0].height);
  im.v.assign(p.intensity.begin() + p.offsets[0], p.intensity.begin() + p.offsets[0] + size_t(im.w) * im.h);
  return im;
}

}  // namespace

std::vector<StereoMatch> match_static_pairs(const GpuFrame& frame, const RigModel& model,
                                            const std::vector<CameraPair>& pairs,
                                            const Eigen::VectorXd& theta0) {
  constexpr int R = 3;        // 7x7 patches
  constexpr int kBand = 12;   // +- px across the rest epipolar line
  std::vector<HostImage> img(frame.num_cameras());
  std::vector<bool> have(frame.num_cameras(), false);
  std::vector<StereoMatch> matches;
  for (const auto& pr : pairs) {
    const int i = pr.key_cam, j = pr.frame_cam;
    if (i == j) continue;
    for (int c : {i, j})
      if (!have[c]) img[c] = host_level0(frame, c), have[c] = true;
    const HostImage &A = img[i], &B = img[j];
    const PinholeLevel &ki = frame.intrinsics(i)[0], &kj = frame.intrinsics(j)[0];
    const Eigen::Isometry3d T = model.cam_from_rig(j, theta0) * model.cam_from_rig(i, theta0).inverse();
    const int max_along = std::max(8, B.w / 3);
    const int kCell = stereo_match_cell(A.w, A.h);  // one candidate per cell
    for (int cy = R + 1; cy + kCell < A.h - R - 1; cy += kCell)
      for (int cx = R + 1; cx + kCell < A.w - R - 1; cx += kCell) {
        // The most textured pixel of the cell (smaller structure-tensor eigenvalue).
        double best_e = 0;
        int bx = -1, by = -1;
        for (int y = cy; y < cy + kCell; y += 2)
          for (int x = cx; x < cx + kCell; x += 2) {
            double sxx = 0, syy = 0, sxy = 0;
            for (int dy = -R; dy <= R; ++dy)
              for (int dx = -R; dx <= R; ++dx) {
                const double gx = 0.5 * (A.at(x + dx + 1, y + dy) - A.at(x + dx - 1, y + dy));
                const double gy = 0.5 * (A.at(x + dx, y + dy + 1) - A.at(x + dx, y + dy - 1));
                sxx += gx * gx, syy += gy * gy, sxy += gx * gy;
              }
            const double tr = 0.5 * (sxx + syy);
            const double e = tr - std::sqrt(std::max(0.0, tr * tr - (sxx * syy - sxy * sxy)));
            if (e > best_e) best_e = e, bx = x, by = y;
          }
        if (bx < 0 || best_e < 49.0 * 25.0) continue;  // mean min-eigenvalue >= 25 (5 per px)
        float pa[(2 * R + 1) * (2 * R + 1)];
        double ma = 0;
        int n = 0;
        for (int dy = -R; dy <= R; ++dy)
          for (int dx = -R; dx <= R; ++dx) ma += (pa[n++] = A.at(bx + dx, by + dy));
        ma /= n;
        double va = 0;
        for (int q = 0; q < n; ++q) va += (pa[q] - ma) * (pa[q] - ma);
        if (va <= 0) continue;
        const Eigen::Vector3d ray((bx - ki.cx) / ki.fx, (by - ki.cy) / ki.fy, 1.0);
        const Eigen::Vector3d p_inf = T.linear() * ray;
        if (p_inf.z() <= 1e-6) continue;
        const Eigen::Vector2d s0(kj.fx * p_inf.x() / p_inf.z() + kj.cx, kj.fy * p_inf.y() / p_inf.z() + kj.cy);
        const Eigen::Vector3d p_near = p_inf + T.translation() * 0.05;  // some inverse depth
        if (p_near.z() <= 1e-6) continue;
        Eigen::Vector2d e(kj.fx * p_near.x() / p_near.z() + kj.cx - s0.x(), kj.fy * p_near.y() / p_near.z() + kj.cy - s0.y());
        if (e.norm() < 1e-9) continue;
        e.normalize();
        const Eigen::Vector2d nrm(-e.y(), e.x());
        auto zncc = [&](double a, double b) {
          const Eigen::Vector2d q = s0 + a * e + b * nrm;
          if (q.x() < R + 1 || q.y() < R + 1 || q.x() > B.w - R - 2 || q.y() > B.h - R - 2) return -2.0;
          float pb[(2 * R + 1) * (2 * R + 1)];
          double mb = 0;
          int m = 0;
          for (int dy = -R; dy <= R; ++dy)
            for (int dx = -R; dx <= R; ++dx) mb += (pb[m++] = B.bilinear(q.x() + dx, q.y() + dy));
          mb /= m;
          double vb = 0, cab = 0;
          for (int t = 0; t < m; ++t) vb += (pb[t] - mb) * (pb[t] - mb), cab += (pa[t] - ma) * (pb[t] - mb);
          return vb > 0 ? cab / std::sqrt(va * vb) : -2.0;
        };
        double best = -2, second = -2;
        int ba = 0, bb = 0;
        for (int a = -2; a <= max_along; ++a)
          for (int b = -kBand; b <= kBand; ++b) {
            const double z = zncc(a, b);
            if (z > best) {
              if (std::abs(a - ba) > 2 || std::abs(b - bb) > 2) second = std::max(second, best);
              best = z, ba = a, bb = b;
            } else if (z > second && (std::abs(a - ba) > 2 || std::abs(b - bb) > 2)) {
              second = z;
            }
          }
        if (best < 0.9 || second > best - 0.02) continue;
        // Sub-pixel across the line (the direction the rig parameters move it) by a parabola.
        const double zm = zncc(ba, bb - 1), z0 = best, zp = zncc(ba, bb + 1);
        const double den = zm - 2 * z0 + zp;
        const double db = den < 0 ? std::clamp(0.5 * (zm - zp) / den, -0.5, 0.5) : 0.0;
        const double am = zncc(ba - 1, bb), ap = zncc(ba + 1, bb);
        const double dena = am - 2 * z0 + ap;
        const double da = dena < 0 ? std::clamp(0.5 * (am - ap) / dena, -0.5, 0.5) : 0.0;
        const Eigen::Vector2d q = s0 + (ba + da) * e + (bb + db) * nrm;
        matches.push_back({i, j, ray, Eigen::Vector3d((q.x() - kj.cx) / kj.fx, (q.y() - kj.cy) / kj.fy, 1.0)});
      }
  }
  return matches;
}

}  // namespace flexvo::reference
