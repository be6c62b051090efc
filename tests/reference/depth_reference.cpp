// CPU references of the depth kernels in double precision. They follow the paper's steps
// directly (all SSDs stored, then argmin and runner-up) rather than the kernels' streaming form.
#include "reference/depth_reference.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace flexvo::reference {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();

// One camera's image at one pyramid level in the packed intensities.
struct Level {
  uint32_t off, w, h;
};
Level level0(const gpu::DepthCamera& c) { return {c.offset, c.width, c.height}; }
Level level1(const gpu::DepthCamera& c) {
  return {c.offset1, std::max(c.width / 2u, 1u), std::max(c.height / 2u, 1u)};
}

// Bilinear, the position clamped to the image.
double bilinear(const std::vector<float>& img, const Level& c, Vec2 pos) {
  pos = pos.cwiseMax(Vec2(0, 0)).cwiseMin(Vec2(c.w - 1.0, c.h - 1.0));
  const int x0 = std::min(int(std::floor(pos.x())), std::max(int(c.w) - 2, 0));
  const int y0 = std::min(int(std::floor(pos.y())), std::max(int(c.h) - 2, 0));
  const double ax = pos.x() - x0, ay = pos.y() - y0;
  auto at = [&](int x, int y) { return double(img[c.off + size_t(y) * c.w + x]); };
  const double top = at(x0, y0) * (1 - ax) + at(x0 + 1, y0) * ax;
  const double bottom = at(x0, y0 + 1) * (1 - ax) + at(x0 + 1, y0 + 1) * ax;
  return top * (1 - ay) + bottom * ay;
}

bool inside(Vec2 q, double margin, const gpu::DepthCamera& c) {
  return q.x() >= margin && q.y() >= margin && q.x() <= c.width - 1.0 - margin &&
         q.y() <= c.height - 1.0 - margin;
}

Vec2 project(const Vec3& q, double fx, double fy, double cx, double cy) {
  return {fx * q.x() / q.z() + cx, fy * q.y() / q.z() + cy};
}

// d(projection of a + rho t) / d rho.
Vec2 line_derivative(const Vec3& q, const Vec3& t, double fx, double fy) {
  return Vec2(fx * (t.x() * q.z() - q.x() * t.z()), fy * (t.y() * q.z() - q.y() * t.z())) /
         (q.z() * q.z());
}

SearchResult search_pixel(const SearchInputs& in, const gpu::DepthSearchParams& p,
                          const gpu::DepthPair& pr, int x, int y) {
  SearchResult r;
  const auto& ci = (*in.cams)[pr.key_cam];
  const auto& cj = (*in.cams)[pr.frame_cam];
  const auto& s = (*in.state)[ci.offset + size_t(y) * ci.width + x];
  if (p.sample_stride > 1 && (x % int(p.sample_stride) != int(p.sample_stride / 2) ||
                              y % int(p.sample_stride) != int(p.sample_stride / 2)))
    return r;  // (the kernel writes nothing for these pixels)
  if (s.blacklist > (s.validity > 0 ? p.max_blacklist : p.max_blacklist_new)) return r;
  const gpu::PackedPose& T = pr.camj_from_cami;
  Eigen::Matrix3d R;
  R << T.r00, T.r01, T.r02, T.r10, T.r11, T.r12, T.r20, T.r21, T.r22;
  const Vec3 t(T.t0, T.t1, T.t2);
  const Vec2 pix(x, y);
  const Vec3 ray((x - double(pr.cxi)) / pr.fxi, (y - double(pr.cyi)) / pr.fyi, 1.0);
  const Vec3 a = R * ray;

  double lo = p.min_idepth, hi = p.max_idepth;
  if (s.validity > 0) {
    const double k = double(p.prior_sigmas) * std::sqrt(double(s.var));
    lo = std::max(double(s.idepth) - k, double(p.min_idepth));
    hi = std::min(double(s.idepth) + k, double(p.max_idepth));
  }
  const double min_z = 1e-3;
  if (std::abs(t.z()) > 1e-12) {
    const double r0 = (min_z - a.z()) / t.z();
    if (t.z() > 0) lo = std::max(lo, r0);
    else hi = std::min(hi, r0);
  } else if (a.z() < min_z) {
    hi = lo - 1;
  }
  if (!(hi > lo)) {
    r.status = FLEXVO_OBS_OUT_OF_IMAGE;
    return r;
  }
  const Vec2 pa = project(a + lo * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
  const Vec2 pb = project(a + hi * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
  const double mid = 0.5 * (lo + hi);
  const Vec3 qm = a + mid * t;
  const Vec2 dmid = line_derivative(qm, t, pr.fxj, pr.fyj);
  if (dmid.norm() * (double(p.max_idepth) - p.min_idepth) < 0.5) return r;  // no baseline
  const Vec2 ej = dmid.normalized();
  double s0 = 0, s1 = (pb - pa).dot(ej);
  if (s1 < p.min_search_px) {
    const double pad = 0.5 * (p.min_search_px - s1);
    s0 -= pad;
    s1 += pad;
  }
  const int hw = s.validity > 0 ? 2 : p.init_half_window;  // 5 samples around a prior
  const int nw = 2 * hw + 1;
  const Vec2 m = double(hw) * ej.cwiseAbs();  // the window's reach per axis
  const Vec2 lim_lo = m, lim_hi = Vec2(cj.width - 1.0, cj.height - 1.0) - m;
  for (int k = 0; k < 2; ++k) {
    if (std::abs(ej[k]) < 1e-9) {
      if (pa[k] < lim_lo[k] || pa[k] > lim_hi[k]) s1 = s0 - 1;
    } else {
      double u0 = (lim_lo[k] - pa[k]) / ej[k], u1 = (lim_hi[k] - pa[k]) / ej[k];
      if (u0 > u1) std::swap(u0, u1);
      s0 = std::max(s0, u0);
      s1 = std::min(s1, u1);
    }
  }
  if (!(s1 >= s0)) {
    r.status = FLEXVO_OBS_OUT_OF_IMAGE;
    return r;
  }
  const Vec2 start = pa + s0 * ej;
  const int steps = std::min(int(std::floor(s1 - s0 + 1e-3)) + 1, int(p.max_steps));
  r.steps = steps;

  // Keyframe line direction: through the pixel and the epipole, oriented like ej.
  const Vec3 c = -(R.transpose() * t);
  Vec2 ei(pr.fxi * c.x() - c.z() * (x - double(pr.cxi)),
          pr.fyi * c.y() - c.z() * (y - double(pr.cyi)));
  if (ei.norm() < 1e-12) return r;
  ei.normalize();
  double scale;  // frame px per keyframe px along the line, at the range centre
  {
    const Vec2 pix2 = pix + ei;
    const Vec3 ray2((pix2.x() - pr.cxi) / pr.fxi, (pix2.y() - pr.cyi) / pr.fyi, 1.0);
    const Vec2 q1 = project(qm, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
    const Vec2 q2 = project(R * ray2 + mid * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
    if ((q2 - q1).dot(ej) < 0) ei = -ei;
    scale = 1.0;  // at the prior's depth; no prior: 1
    if (s.validity > 0) {
      const Vec3 qs = a + double(s.idepth) * t;
      if (qs.z() > min_z)
        scale = (project(R * ray2 + double(s.idepth) * t, pr.fxj, pr.fyj, pr.cxj, pr.cyj) -
                 project(qs, pr.fxj, pr.fyj, pr.cxj, pr.cyj))
                    .norm();
    }
  }
  if (!(scale >= p.min_scale && scale <= p.max_scale)) return r;
  const Vec2 step_i = ei / scale;  // keyframe samples line up with 1-px frame samples
  const size_t gi = 2 * (ci.offset + size_t(y) * ci.width + x);
  const Vec2 g((*in.key_gradient)[gi], (*in.key_gradient)[gi + 1]);
  const double ge = g.dot(ei);
  if (std::abs(ge) < (s.validity > 0 ? p.min_epl_grad : p.min_epl_grad_new)) return r;
  if (!inside(pix - hw * step_i, 0, ci) || !inside(pix + hw * step_i, 0, ci)) {
    r.status = FLEXVO_OBS_OUT_OF_IMAGE;
    return r;
  }
  // SSDs of the 2 h + 1 keyframe samples around q (spaced step_i) against positions
  // start + i ej, i in [0, n), at level l (coordinates of that level).
  auto line_ssd = [&](int h, const Level& li, const Level& lj, Vec2 q, Vec2 start_l, int n) {
    std::vector<double> ref(2 * h + 1), ssd(n);
    for (int k = 0; k <= 2 * h; ++k)
      ref[k] = pr.gain * bilinear(*in.key_intensity, li, q + (k - h) * step_i) + pr.bias;
    for (int i = 0; i < n; ++i) {
      double e = 0, sum = 0;
      for (int k = 0; k <= 2 * h; ++k) {
        const double d = bilinear(*in.frame_intensity, lj, start_l + double(i + k - h) * ej) - ref[k];
        e += d * d;
        sum += d;
      }
      ssd[i] = p.zero_mean ? e - sum * sum / (2 * h + 1) : e;
    }
    return ssd;
  };
  // argmin (the first), the least SSD not adjacent to it (and where: the first such) and the
  // least of any other.
  auto minima = [](const std::vector<double>& ssd, int& ib, int& is, double& second,
                   double& runner_up) {
    ib = 0;
    for (int i = 1; i < int(ssd.size()); ++i)
      if (ssd[i] < ssd[ib]) ib = i;
    is = -1;
    second = runner_up = kInf;
    for (int i = 0; i < int(ssd.size()); ++i) {
      if (i != ib) runner_up = std::min(runner_up, ssd[i]);
      if (std::abs(i - ib) > 1 && ssd[i] < second) {
        second = ssd[i];
        is = i;
      }
    }
  };
  // A pixel without prior on a long line: coarse to fine (see depth_search.comp). The coarse
  // pass at level 1 over every second position finds the best and the second best; +-3 level-0
  // positions around each refine them; the better is the match, the other its second best.
  struct Refined {
    std::vector<double> ssd;
    int lo = 0, jb = 0, js = -1;
    double second = kInf, runner_up = kInf;
  };
  auto refine = [&](int lo, int hi) {
    Refined f;
    f.lo = lo;
    f.ssd = line_ssd(hw, level0(ci), level0(cj), pix, start + lo * ej, hi - lo + 1);
    minima(f.ssd, f.jb, f.js, f.second, f.runner_up);
    return f;
  };
  const bool two_pass = s.validity <= 0 && p.coarse_min_steps > 0 && steps >= p.coarse_min_steps;
  Refined f;
  double second;
  if (two_pass) {
    const int hc = (p.init_half_window + 1) / 2, nc = (steps - 1) / 2 + 1;
    const auto ssd = line_ssd(hc, level1(ci), level1(cj), 0.5 * pix - Vec2(0.25, 0.25),
                              0.5 * start - Vec2(0.25, 0.25), nc);
    int ic, is;
    double coarse_second;
    minima(ssd, ic, is, coarse_second, r.coarse_runner_up);
    r.coarse_best_ssd = ssd[ic];
    r.best = 2 * ic;
    r.position = s0 + 2 * ic;
    if (ic == 0 || ic == nc - 1) {
      r.status = FLEXVO_OBS_BAD_MATCH;
      return r;
    }
    // +-3 around each; windows that overlap or touch are searched as one.
    int lo_a = std::max(2 * ic - 3, 0), hi_a = std::min(2 * ic + 3, steps - 1);
    int lo_b = 0, hi_b = -1;
    if (is >= 0) {
      lo_b = std::max(2 * is - 3, 0);
      hi_b = std::min(2 * is + 3, steps - 1);
      if (lo_b <= hi_a + 1 && lo_a <= hi_b + 1) {
        lo_a = std::min(lo_a, lo_b);
        hi_a = std::max(hi_a, hi_b);
        hi_b = lo_b - 1;
      }
    }
    f = refine(lo_a, hi_a);
    const bool two = hi_b >= lo_b;
    Refined g;
    if (two) {
      g = refine(lo_b, hi_b);
      if (g.ssd[g.jb] < f.ssd[f.jb]) std::swap(f, g);
    }
    second = f.second;
    r.runner_up = f.runner_up;
    if (two) {
      const int fb = f.lo + f.jb, gb = g.lo + g.jb;
      if (std::abs(gb - fb) >= 2) second = std::min(second, g.ssd[g.jb]);
      // (a near tie of the two refined minima may pick either as the match)
      if (gb != fb) r.runner_up = std::min(r.runner_up, g.ssd[g.jb]);
    }
  } else {
    f = refine(0, steps - 1);
    second = f.second;
    r.runner_up = f.runner_up;
  }
  const auto& ssd = f.ssd;
  const int jb = f.jb, n_f = int(ssd.size());
  const int ib = f.lo + jb;
  r.best = ib;
  r.best_ssd = ssd[jb];
  r.position = s0 + ib;
  if (ssd[jb] * (5.0 / nw) > p.max_ssd) {  // max_ssd is per 5 samples
    r.status = FLEXVO_OBS_BAD_MATCH;
    return r;
  }
  if (jb == 0 || jb == n_f - 1) {  // no verified minimum
    r.status = FLEXVO_OBS_BAD_MATCH;
    return r;
  }
  if (second < p.ambiguity * ssd[jb]) {
    r.status = FLEXVO_OBS_AMBIGUOUS;
    return r;
  }
  double delta = 0;
  {
    const double den = ssd[jb - 1] - 2 * ssd[jb] + ssd[jb + 1];
    if (den > 0) delta = std::clamp(0.5 * (ssd[jb - 1] - ssd[jb + 1]) / den, -0.5, 0.5);
  }
  const double disp = ib + delta;
  const Vec2 hit = start + disp * ej;
  double rho;
  if (std::abs(ej.x()) >= std::abs(ej.y())) {
    const double u = (hit.x() - pr.cxj) / pr.fxj;
    rho = (a.x() - u * a.z()) / (u * t.z() - t.x());
  } else {
    const double v = (hit.y() - pr.cyj) / pr.fyj;
    rho = (a.y() - v * a.z()) / (v * t.z() - t.y());
  }
  r.position = s0 + disp;
  const Vec3 q = a + rho * t;
  if (!(rho > 0) || q.z() <= 0) {
    r.status = FLEXVO_OBS_BAD_MATCH;
    return r;
  }
  const Vec2 dq = line_derivative(q, t, pr.fxj, pr.fyj);
  // sigma_disparity^2 = 2 sigma_noise^2 / (g.e / scale)^2 + sigma_pose^2 |g|^2 / (g.e)^2
  // (§3.1, in frame px), times (d rho / d disparity)^2.
  const double disp_var =
      (2.0 * p.noise_var * scale * scale + double(p.pose_var_px) * g.squaredNorm()) / (ge * ge);
  r.status = FLEXVO_OBS_OK;
  r.idepth = rho;
  r.var = disp_var / dq.squaredNorm();
  return r;
}

// N(x; m, v) with weight 1.
double gauss(double x, double m, double v) {
  return std::exp(-0.5 * (x - m) * (x - m) / v) / std::sqrt(2 * M_PI * v);
}

}  // namespace

std::vector<SearchResult> depth_search(const SearchInputs& in, const gpu::DepthSearchParams& p) {
  size_t total = 0;
  for (const auto& pr : *in.pairs)
    total = std::max(total, size_t(pr.obs_offset) + size_t((*in.cams)[pr.key_cam].width) *
                                                         (*in.cams)[pr.key_cam].height);
  std::vector<SearchResult> out(total);
  for (uint32_t k = 0; k < p.num_pairs; ++k) {
    const auto& pr = (*in.pairs)[k];
    const auto& ci = (*in.cams)[pr.key_cam];
    for (uint32_t y = 0; y < ci.height; ++y)
      for (uint32_t x = 0; x < ci.width; ++x)
        out[pr.obs_offset + y * ci.width + x] = search_pixel(in, p, pr, int(x), int(y));
  }
  return out;
}

std::vector<Brightness> depth_brightness(const SearchInputs& in,
                                         const gpu::DepthBrightnessParams& p) {
  std::vector<Brightness> out;
  for (uint32_t k = 0; k < p.num_pairs; ++k) {
    const auto& pr = (*in.pairs)[k];
    const auto& ci = (*in.cams)[pr.key_cam];
    const auto& cj = (*in.cams)[pr.frame_cam];
    const gpu::PackedPose& T = pr.camj_from_cami;
    Eigen::Matrix3d R;
    R << T.r00, T.r01, T.r02, T.r10, T.r11, T.r12, T.r20, T.r21, T.r22;
    const Vec3 t(T.t0, T.t1, T.t2);
    Brightness b{pr.gain, pr.bias, false};  // as the host starts it
    for (uint32_t pass = 0; pass < 2; ++pass) {
      // Moments (n, Sx, Sxx, Sy, Syy) and weighted correspondences (Sw, Swx, Swy, Swxx, Swyy,
      // Swxy, n), intensities centred at 128.
      double m[5] = {0, 0, 0, 0, 0}, c[7] = {0, 0, 0, 0, 0, 0, 0};
      for (uint32_t y = p.stride / 2; y < ci.height; y += p.stride)
        for (uint32_t x = p.stride / 2; x < ci.width; x += p.stride) {
          const size_t px = ci.offset + size_t(y) * ci.width + x;
          const double xi = (*in.key_intensity)[px] - 128.0;
          if (x < cj.width && y < cj.height) {
            const double yj = (*in.frame_intensity)[cj.offset + size_t(y) * cj.width + x] - 128.0;
            m[0] += 1, m[1] += xi, m[2] += xi * xi, m[3] += yj, m[4] += yj * yj;
          }
          const auto& s = (*in.state)[px];
          if (!(s.validity > 0 && s.idepth > 0)) continue;
          // The keyframe sampled as blurred as the frame's bilinear samples are on average.
          const Vec2 pk = Vec2(x, y) + Vec2::Constant(FLEXVO_BRIGHTNESS_OFFSET);
          const double xs = bilinear(*in.key_intensity, level0(ci), pk) - 128.0;
          const Vec3 ray((pk.x() - pr.cxi) / pr.fxi, (pk.y() - pr.cyi) / pr.fyi, 1.0);
          const Vec3 q = R * ray + double(s.idepth) * t;
          if (!(q.z() > 1e-3 * s.idepth)) continue;
          const Vec2 qj = project(q, pr.fxj, pr.fyj, pr.cxj, pr.cyj);
          if (!(qj.x() >= 1 && qj.y() >= 1 && qj.x() <= cj.width - 2.0 && qj.y() <= cj.height - 2.0))
            continue;
          const double yj = bilinear(*in.frame_intensity, level0(cj), qj) - 128.0;
          const Vec2 g((*in.key_gradient)[2 * px], (*in.key_gradient)[2 * px + 1]);
          double w = 1.0 / (1.0 + g.squaredNorm() / p.grad_var);
          if (pass == 1) {
            const double u = (yj + 128.0 - (b.gain * (xs + 128.0) + b.bias)) / p.inlier_k;
            w *= std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
          }
          c[0] += w, c[1] += w * xs, c[2] += w * yj, c[3] += w * xs * xs, c[4] += w * yj * yj;
          c[5] += w * xs * yj, c[6] += 1;
        }
      // Pass 0: the ratio of standard deviations (the reduced major axis) of the
      // correspondences, else of the moments; pass 1: least squares about pass 0's line. The
      // line through the (weighted) means.
      double gain = 0, cb = 0;
      bool fitted = false, from_c = false;
      if (c[6] >= p.min_samples && c[0] > 0) {
        const double mx = c[1] / c[0], my = c[2] / c[0];
        const double vxx = c[3] / c[0] - mx * mx, vyy = c[4] / c[0] - my * my;
        const double vxy = c[5] / c[0] - mx * my;
        if (vxx > 1 && vyy > 0 && vxy > 0)
          gain = pass == 1 ? vxy / vxx : std::sqrt(vyy / vxx), cb = my - gain * mx,
          fitted = from_c = true;
      }
      if (!fitted && pass == 0 && p.use_moments && m[0] >= p.min_samples) {
        const double mx = m[1] / m[0], my = m[3] / m[0];
        const double vxx = m[2] / m[0] - mx * mx, vyy = m[4] / m[0] - my * my;
        if (vxx > 1 && vyy > 0) gain = std::sqrt(vyy / vxx), cb = my - gain * mx, fitted = true;
      }
      if (fitted && gain >= p.min_gain && gain <= p.max_gain) {
        b.gain = gain;
        b.bias = cb + 128.0 * (1.0 - gain);
        b.from_correspondences = b.from_correspondences || from_c;
      }
    }
    out.push_back(b);
  }
  return out;
}

gpu::DepthState depth_fuse_pixel(gpu::DepthState s, const std::vector<gpu::DepthObs>& obs,
                                 const gpu::DepthFuseParams& p) {
  if (s.blacklist > p.max_blacklist) return s;
  const bool have_prior = s.validity > 0;
  double d0 = s.idepth, v0 = s.var;
  int prior_obs = -1;
  if (!have_prior)
    for (size_t k = 0; k < obs.size(); ++k)
      if (obs[k].status == FLEXVO_OBS_OK && (prior_obs < 0 || obs[k].var < v0)) {
        d0 = obs[k].idepth;
        v0 = obs[k].var;
        prior_obs = int(k);
      }
  int failed = 0, outliers = 0;
  std::vector<double> pd, pv, pw;
  double v_obs_min = have_prior ? 3.0e38 : v0;
  for (size_t k = 0; k < obs.size(); ++k) {
    if (int(k) == prior_obs) continue;
    const auto& o = obs[k];
    if (o.status == FLEXVO_OBS_AMBIGUOUS || o.status == FLEXVO_OBS_BAD_MATCH) ++failed;
    if (o.status != FLEXVO_OBS_OK || (!have_prior && prior_obs < 0)) continue;
    const double diff = o.idepth - d0;
    if (diff * diff > double(p.outlier_sigmas) * p.outlier_sigmas * (v0 + o.var)) {
      ++outliers;
      continue;
    }
    if (pd.size() >= 16) continue;  // as the kernel: at most 16 inliers take part
    v_obs_min = std::min(v_obs_min, double(o.var));
    // Product of eq. 15 written out: d, v and w = N(d; d0, v0) N(d; d1, v1) / N(d; d, v).
    const double v = v0 * o.var / (v0 + o.var);
    const double d = (d0 * o.var + o.idepth * v0) / (v0 + o.var);
    pd.push_back(d);
    pv.push_back(v);
    pw.push_back(gauss(d, d0, v0) * gauss(d, o.idepth, o.var) / gauss(d, d, v));
  }
  if (!have_prior && prior_obs < 0) {
    s.blacklist += failed;
    return s;
  }
  if (!pd.empty()) {
    // Merge of eq. 16.
    double w = 0, d = 0, v = 0;
    for (size_t i = 0; i < pd.size(); ++i) w += pw[i];
    for (size_t i = 0; i < pd.size(); ++i) d += pw[i] * pd[i] / w;
    for (size_t i = 0; i < pd.size(); ++i) v += pw[i] / w * (pv[i] + (pd[i] - d) * (pd[i] - d));
    d0 = d;
    v0 = std::max(v, double(p.obs_correlation) * v_obs_min);  // the correlation floor
  } else if (have_prior && outliers + failed > 0) {
    v0 *= std::pow(double(p.fail_var_factor), outliers + failed);  // trust it less
  }
  const int base = have_prior ? s.validity : 1;
  s.idepth = float(d0);
  s.var = float(v0);
  s.validity = (have_prior && pd.empty()) ? std::max(s.validity - outliers - failed, 0)
                                          : std::min(base + int(pd.size()), p.max_validity);
  s.blacklist += outliers + failed;
  if (!(v0 <= p.max_var) || !(d0 > 0) || s.blacklist > p.max_blacklist) s.validity = 0;
  return s;
}

std::vector<gpu::DepthState> depth_fuse(const std::vector<gpu::DepthState>& state,
                                        const std::vector<gpu::DepthCamera>& cams,
                                        const std::vector<gpu::DepthPair>& pairs,
                                        const std::vector<gpu::DepthObs>& obs,
                                        const gpu::DepthFuseParams& p) {
  std::vector<gpu::DepthState> out = state;
  for (uint32_t c = 0; c < cams.size(); ++c)
    for (uint32_t i = 0; i < cams[c].width * cams[c].height; ++i) {
      std::vector<gpu::DepthObs> mine;
      for (uint32_t k = 0; k < p.num_pairs; ++k)
        if (pairs[k].key_cam == c) mine.push_back(obs[pairs[k].obs_offset + i]);
      out[cams[c].offset + i] = depth_fuse_pixel(state[cams[c].offset + i], mine, p);
    }
  return out;
}

std::vector<gpu::DepthState> depth_regularise(const std::vector<gpu::DepthState>& state,
                                              const std::vector<gpu::DepthCamera>& cams,
                                              const gpu::DepthRegulariseParams& p) {
  std::vector<gpu::DepthState> out = state;
  const double k2 = double(p.agree_sigmas) * p.agree_sigmas;
  for (const auto& cam : cams)
    for (int y = 0; y < int(cam.height); ++y)
      for (int x = 0; x < int(cam.width); ++x) {
        auto at = [&](int xx, int yy) -> const gpu::DepthState& {
          return state[cam.offset + size_t(yy) * cam.width + xx];
        };
        gpu::DepthState s = at(x, y);
        const int x0 = std::max(x - p.radius, 0), x1 = std::min(x + p.radius, int(cam.width) - 1);
        const int y0 = std::max(y - p.radius, 0), y1 = std::min(y + p.radius, int(cam.height) - 1);
        if (s.validity > 0) {
          double sw = 1.0 / s.var, swd = s.idepth / double(s.var);
          int support = 0;
          for (int yy = y0; yy <= y1; ++yy)
            for (int xx = x0; xx <= x1; ++xx) {
              if (xx == x && yy == y) continue;
              const auto& q = at(xx, yy);
              if (q.validity <= 0) continue;
              const double diff = double(q.idepth) - s.idepth;
              if (diff * diff > k2 * (double(s.var) + q.var)) continue;
              ++support;
              sw += 1.0 / q.var;
              swd += q.idepth / double(q.var);
            }
          if (support < p.min_support) s.validity = 0;
          else if (p.smoothing) s.idepth = float(swd / sw);
        } else if (p.fill_min > 0) {
          double sw = 0, swd = 0;
          for (int yy = y0; yy <= y1; ++yy)
            for (int xx = x0; xx <= x1; ++xx) {
              const auto& q = at(xx, yy);
              if (q.validity <= 0) continue;
              sw += 1.0 / q.var;
              swd += q.idepth / double(q.var);
            }
          if (sw > 0) {
            const double mean = swd / sw;
            int agree = 0;
            double sv = 0;
            for (int yy = y0; yy <= y1; ++yy)
              for (int xx = x0; xx <= x1; ++xx) {
                const auto& q = at(xx, yy);
                if (q.validity <= 0) continue;
                const double diff = q.idepth - mean;
                if (diff * diff > k2 * q.var) continue;
                ++agree;
                sv += q.var;
              }
            if (agree >= p.fill_min) {
              s.idepth = float(mean);
              s.var = float(sv / agree);
              s.validity = 1;
            }
          }
        }
        out[cam.offset + size_t(y) * cam.width + x] = s;
      }
  return out;
}

}  // namespace flexvo::reference
