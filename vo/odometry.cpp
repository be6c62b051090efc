// The odometry pipeline of docs/DESIGN.md: initialise from static stereo, track every frame against
// the keyframe, then either refine the keyframe's depth or propagate it to a new keyframe.
#include "vo/odometry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <random>

#include "rigs/camera.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "runtime/image_ops.h"
#include "runtime/stream.h"
#include "vo/device_limits.h"
#include "vo/frame.h"
#include "vo/keyframe_points.h"

namespace flexvo {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool finite_pose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

std::string resolve_rig_model(const std::string& name, int cameras) {
  if (name != "auto") return name;
  return cameras == 2 ? "stereo3" : "rigid";
}


// Rig parameters of the first frame from its own stereo geometry. The keyframe's static stereo
// searches along epipolar lines of the current rig estimate; at the first frame that estimate
// is the calibration at rest, but a flexible rig is already bent there (paper-720p frame 0:
// roll -0.42, tilt 0.53 deg, i.e. ~5 px of vertical epipolar error at 640x360), and static
// stereo with rest parameters gave 23% of the depth within 3% instead of 70% (30 frames: ATE
// 2.9% -> 1.7% of path, rig roll/tilt RMSE 0.25/0.40 -> 0.015/0.008 deg). So: match textured
// patches of each static pair by ZNCC in a band around the rest epipolar line, then fit theta
// to the matches' epipolar distance (Gauss-Newton, Huber, weak prior towards theta0; pan
// parameters fixed, see below).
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

struct StereoMatch {
  int i = 0, j = 0;
  Eigen::Vector3d xi, xj;  // normalised image coordinates (z = 1)
};

Eigen::VectorXd calibrate_static_params(const GpuFrame& frame, const RigModel& model,
                                        const std::vector<CameraPair>& pairs,
                                        const Eigen::VectorXd& theta0) {
  const int k = model.num_params();
  if (k == 0) return theta0;
  constexpr int R = 3;        // 7x7 patches
  constexpr int kBand = 12;   // +- px across the rest epipolar line
  constexpr int kCell = 16;   // one candidate per cell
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
  if (matches.size() < 30) return theta0;
  auto residuals = [&](const Eigen::VectorXd& th) {
    Eigen::VectorXd r(matches.size());
    std::vector<Eigen::Isometry3d> cfr;
    for (int c = 0; c < frame.num_cameras(); ++c) cfr.push_back(model.cam_from_rig(c, th));
    for (size_t m = 0; m < matches.size(); ++m) {
      const auto& mt = matches[m];
      const Eigen::Isometry3d T = cfr[mt.j] * cfr[mt.i].inverse();
      const Eigen::Vector3d t = T.translation();
      Eigen::Matrix3d tx;
      tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
      const Eigen::Vector3d l = tx * T.linear() * mt.xi;
      r[m] = mt.xj.dot(l) / std::max(1e-12, l.head<2>().norm()) * frame.intrinsics(mt.j)[0].fx;
    }
    return r;
  };
  const double prior_sigma = 1.0 * M_PI / 180.0, px_sigma = 0.5, huber = 1.0;
  const std::vector<std::string> names = model.param_names();
  Eigen::VectorXd th = theta0;
  for (int it = 0; it < 15; ++it) {
    const Eigen::VectorXd r = residuals(th);
    Eigen::MatrixXd J(r.size(), k);
    for (int p = 0; p < k; ++p) {
      Eigen::VectorXd a = th, b = th;
      a[p] += 1e-6, b[p] -= 1e-6;
      J.col(p) = (residuals(a) - residuals(b)) / 2e-6;
    }
    Eigen::MatrixXd H = Eigen::MatrixXd::Identity(k, k) / (prior_sigma * prior_sigma);
    Eigen::VectorXd g = (th - theta0) / (prior_sigma * prior_sigma);
    for (int m = 0; m < r.size(); ++m) {
      const double w = (std::abs(r[m]) <= huber ? 1.0 : huber / std::abs(r[m])) / (px_sigma * px_sigma);
      H += w * J.row(m).transpose() * J.row(m);
      g += w * J.row(m).transpose() * r[m];
    }
    // Pan (rotation about the axis orthogonal to the baseline and the viewing direction) moves
    // matches along the epipolar lines, i.e. it trades against the absolute depth scale; static
    // stereo cannot tell it apart (fitted freely it came out 0.07 deg off on paper-720p, a 4.5%
    // depth scale error), so it stays at theta0, the calibration.
    for (int p = 0; p < k; ++p)
      if (names[p].find("pan") != std::string::npos) {
        H.row(p).setZero(), H.col(p).setZero(), H(p, p) = 1.0, g[p] = 0.0;
      }
    const Eigen::VectorXd d = H.ldlt().solve(-g);
    if (!d.allFinite()) return theta0;
    th += d;
    if (d.lpNorm<Eigen::Infinity>() < 1e-7) break;
  }
  return th.allFinite() ? th : theta0;
}

}  // namespace

const char* odometry_status_name(OdometryStatus s) {
  switch (s) {
    case OdometryStatus::kInitialising: return "initialising";
    case OdometryStatus::kOk: return "ok";
    case OdometryStatus::kWeak: return "weak";
    case OdometryStatus::kLost: return "lost";
    case OdometryStatus::kReinitialised: return "reinitialised";
  }
  return "?";
}

struct Odometry::Impl {
  Impl(vk::Context& c, const Rig& r, const OdometryOptions& o, RigModel& m, OdometryObserver* obs)
      : ctx(c), rig(r), options(o), model(m), observer(obs), ops(c),
        frame(c, ops, rig, usable_levels(r, o.pyramid_levels)), stream(c),
        tracker(c, rig, m, tracker_options(o, r)),
        mapper(c, rig, mapper_options(o, r.num_cameras())), rng(o.seed) {}

  static std::string pairs_spec(const OdometryOptions& o, int n) {
    if (o.pairs != "auto") return o.pairs;
    return n > 1 ? "all+S" : "L2L";
  }
  // Pyramid levels whose coarsest image is still >= 10 px in its smaller dimension for every
  // camera: 6 levels track real KITTI (1241x376 -> 39x12) from a zero-motion guess, but
  // kitti-like 620x188 at its 6th level (19x6) diverged (ATE 11000% of path); 5 there.
  static int usable_levels(const Rig& rig, int max_levels) {
    int levels = max_levels;
    for (const auto& cam : rig.cameras)
      while (levels > 1 && (std::min(cam.width, cam.height) >> (levels - 1)) < 10) --levels;
    return levels;
  }
  static TrackerOptions tracker_options(const OdometryOptions& o, const Rig& r) {
    const int n = r.num_cameras();
    TrackerOptions t = o.tracker;
    std::string spec = o.tracking_pairs.empty() ? pairs_spec(o, n) : o.tracking_pairs;
    t.tracking_pairs = spec;
    t.levels = std::min(t.levels, usable_levels(r, o.pyramid_levels));
    return t;
  }
  static MapperOptions mapper_options(const OdometryOptions& o, int n) {
    MapperOptions m = o.mapper;
    m.pairs = o.mapping_pairs.empty() ? pairs_spec(o, n) : o.mapping_pairs;
    return m;
  }

  // The mapper's work of its last call: counters, and GPU ms per stage as "map.<stage>" (summed
  // over the calls of one frame; absent where the queue has no timestamps).
  void add_mapper_counters(OdometryResult& r) const {
    for (const auto& [name, value] : mapper.counters()) r.counters[name] += value;
    for (const auto& st : mapper.stage_times())
      if (std::isfinite(st.gpu_ms)) r.times.ms["map." + st.name] += st.gpu_ms;
  }

  static bool oracle_has_depth(const FrameOracle* oracle) {
    return oracle && !oracle->inverse_depth.empty();
  }

  // Tracking results ranked: a better status first, then the lower residual.
  static bool better(const TrackResult& a, const TrackResult& b) {
    auto rank = [](TrackStatus s) { return s == TrackStatus::kOk ? 0 : s == TrackStatus::kWeak ? 1 : 2; };
    if (rank(a.status) != rank(b.status)) return rank(a.status) < rank(b.status);
    return a.residual_rms < b.residual_rms;
  }

  // Starting points other than the constant-velocity guess (rigf_from_rigk), scored by their
  // mean photometric energy on a coarse level; the best `count` are returned, best first.
  std::vector<Eigen::Isometry3d> best_hypotheses(const Eigen::Isometry3d& cv_guess,
                                                 const Eigen::VectorXd& theta, int count,
                                                 double angle_deg, TrackResult& work) {
    const Eigen::Isometry3d prev_from_next = world_prev.inverse() * world_from_kf * cv_guess.inverse();
    const Vec6 v = se3_log(prev_from_next);
    std::vector<Eigen::Isometry3d> prev_from_cand;
    for (double scale : {0.0, 0.5, 2.0}) prev_from_cand.push_back(se3_exp(scale * v));
    const double a = angle_deg * M_PI / 180.0;
    for (int axis = 0; axis < 3; ++axis)
      for (double sign : {-1.0, 1.0}) {
        Vec6 w = Vec6::Zero();
        w[3 + axis] = sign * a;
        prev_from_cand.push_back(prev_from_next * se3_exp(w));
      }
    const int coarse = std::max(0, std::min(tracker.options().levels, frame.num_levels()) - 2);
    std::vector<std::pair<double, Eigen::Isometry3d>> scored;
    for (const auto& pc : prev_from_cand) {
      const Eigen::Isometry3d rigf_from_rigk = normalized((world_prev * pc).inverse() * world_from_kf);
      scored.push_back({tracker.energy_at(coarse, rigf_from_rigk, theta, &work), rigf_from_rigk});
    }
    std::stable_sort(scored.begin(), scored.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    std::vector<Eigen::Isometry3d> out;
    for (int i = 0; i < std::min<int>(count, int(scored.size())); ++i)
      if (std::isfinite(scored[i].first)) out.push_back(scored[i].second);
    return out;
  }

  // Inverse depth of every keyframe camera estimated with rig parameters th0, triangulated
  // again with th (the same pixel matched in the camera's first static partner).
  std::vector<cv::Mat> retriangulate(const std::vector<cv::Mat>& depth, const Eigen::VectorXd& th0,
                                     const Eigen::VectorXd& th) const {
    std::vector<cv::Mat> out;
    for (const auto& d : depth) out.push_back(d.clone());
    std::vector<bool> done(rig.num_cameras(), false);
    for (const auto& pr : mapper.pairs().static_pairs) {
      const int i = pr.key_cam, j = pr.frame_cam;
      if (done[i]) continue;
      done[i] = true;
      const Eigen::Isometry3d T0 = model.cam_from_rig(j, th0) * model.cam_from_rig(i, th0).inverse();
      const Eigen::Isometry3d Tp = model.cam_from_rig(j, th) * model.cam_from_rig(i, th).inverse();
      const CameraCalibration& ki = rig.cameras[i];
      const Eigen::Vector3d t = Tp.translation();
      cv::Mat& o = out[i];
      for (int y = 0; y < o.rows; ++y)
        for (int x = 0; x < o.cols; ++x) {
          float& v = o.at<float>(y, x);
          if (!(std::isfinite(v) && v > 0)) continue;
          const Eigen::Vector3d ray((x - ki.cx) / ki.fx, (y - ki.cy) / ki.fy, 1.0);
          const Eigen::Vector3d X = T0 * (ray / double(v));
          const Eigen::Vector3d a = Tp.linear() * ray;
          const double u = X.x() / X.z(), w = X.y() / X.z();
          const double dx = u * t.z() - t.x(), dy = w * t.z() - t.y();
          const double rho = std::abs(dx) >= std::abs(dy) ? (a.x() - u * a.z()) / dx
                                                          : (a.y() - w * a.z()) / dy;
          v = X.z() > 0 && rho > 0 && std::isfinite(rho) ? float(rho) : NAN;
        }
    }
    return out;
  }

  std::vector<Eigen::Isometry3d> cam_from_rig(const Eigen::VectorXd& theta) const {
    std::vector<Eigen::Isometry3d> out;
    for (int c = 0; c < rig.num_cameras(); ++c) out.push_back(model.cam_from_rig(c, theta));
    return out;
  }

  std::vector<cv::Mat> mapper_depth() {
    std::vector<cv::Mat> d;
    for (int c = 0; c < rig.num_cameras(); ++c) {
      d.push_back(mapper.inverse_depth(c));
      bytes_read += double(d.back().total()) * sizeof(gpu::DepthState);
    }
    return d;
  }

  double mean_inverse_depth(const std::vector<cv::Mat>& depth) const {
    double sum = 0;
    size_t n = 0;
    for (const auto& m : depth)
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) {
          const float v = m.at<float>(y, x);
          if (std::isfinite(v) && v > 0) {
            sum += v;
            ++n;
          }
        }
    return n ? sum / double(n) : 1.0;
  }

  // One-camera rigs (or no static pairs): random inverse depth around 1 with high variance on
  // textured pixels, as LSD-SLAM initialises; the scale is then arbitrary.
  void random_initialise() {
    std::vector<cv::Mat> d, v;
    std::uniform_real_distribution<float> u(0.5f, 1.5f);
    for (const auto& cam : rig.cameras) {
      cv::Mat dm(cam.height, cam.width, CV_32F, cv::Scalar(NAN));
      cv::Mat vm(cam.height, cam.width, CV_32F, cv::Scalar(NAN));
      for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
          dm.at<float>(y, x) = u(rng);
          vm.at<float>(y, x) = 0.25f;
        }
      d.push_back(dm);
      v.push_back(vm);
    }
    mapper.set_depth(d, v);
  }

  void make_first_keyframe(const Eigen::VectorXd& theta, const FrameOracle* oracle) {
    const auto cfr = cam_from_rig(theta);
    if (oracle && !oracle->inverse_depth.empty()) {
      mapper.set_keyframe(frame, cfr);
      set_oracle_depth(oracle->inverse_depth);
    } else if (mapper.pairs().static_pairs.empty()) {
      mapper.set_keyframe(frame, cfr);
      random_initialise();
    } else {
      mapper.initialise(frame, cfr);
    }
  }

  void set_oracle_depth(const std::vector<cv::Mat>& depth) {
    std::vector<cv::Mat> var;
    for (const auto& d : depth) {
      cv::Mat v(d.size(), CV_32F);
      for (int y = 0; y < d.rows; ++y)
        for (int x = 0; x < d.cols; ++x) {
          const float z = d.at<float>(y, x);
          v.at<float>(y, x) = std::isfinite(z) ? 1e-8f : NAN;
        }
      var.push_back(v);
    }
    mapper.set_depth(depth, var);
  }

  void emit_keyframe() {
    if (!observer || !has_keyframe) return;
    KeyframeEvent e = pending;
    for (int c = 0; c < rig.num_cameras(); ++c) {
      e.inverse_depth.push_back(mapper.inverse_depth(c));
      e.variance.push_back(mapper.variance(c));
      bytes_read += 2.0 * double(e.variance.back().total()) * sizeof(gpu::DepthState);
    }
    observer->on_keyframe(e);
  }

  void start_keyframe(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                      const Eigen::Isometry3d& world_from_rig,
                      const Eigen::VectorXd& theta, int id) {
    const auto depth = mapper_depth();
    tracker.set_keyframe(frame, depth, theta);
    mean_idepth = mean_inverse_depth(depth);
    world_from_kf = world_from_rig;
    theta_kf = theta;
    frames_since_kf = 0;
    has_keyframe = true;
    pending = KeyframeEvent{};
    pending.id = id;
    pending.frame_index = bundle.index;
    pending.timestamp_ns = bundle.timestamp_ns;
    pending.world_from_rig = world_from_rig;
    pending.rig_params = theta;
    pending.cam_from_rig = cam_from_rig(theta);
    for (const auto& im : images) pending.images.push_back(im.clone());
  }

  vk::Context& ctx;
  Rig rig;
  OdometryOptions options;
  RigModel& model;
  OdometryObserver* observer;
  vk::ImageOps ops;
  GpuFrame frame;
  vk::Stream stream;
  Tracker tracker;
  Mapper mapper;
  std::mt19937 rng;
  RigPriorFilter prior;
  bool pan_settled = false;  // settle_initial_pan ran (or does not apply)
  double bytes_read = 0;  // device-to-host bytes of keyframe maps since the last frame's report

  bool has_keyframe = false;
  bool initialised = false;
  KeyframeEvent pending;
  Eigen::Isometry3d world_from_kf = Eigen::Isometry3d::Identity();
  Eigen::VectorXd theta_kf, theta_prev;
  Eigen::Isometry3d world_prev = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d world_prev2 = Eigen::Isometry3d::Identity();
  int frames_tracked = 0;
  int frames_since_kf = 0;
  // residual_rms of the last tracked frames (not lost), newest last: the reference of
  // suspect_rms_ratio.
  std::deque<double> recent_rms;
  double reference_rms() const {
    if (recent_rms.size() < 3) return std::numeric_limits<double>::quiet_NaN();
    std::vector<double> v(recent_rms.begin(), recent_rms.end());
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
  void remember_rms(double rms) {
    recent_rms.push_back(rms);
    if (recent_rms.size() > 9) recent_rms.pop_front();
  }
  double mean_idepth = 1.0;
  int64_t last_timestamp = 0;
  int keyframe_id = -1;
};

Odometry::Odometry(vk::Context& ctx, const Rig& rig, const OdometryOptions& options,
                   OdometryObserver* observer)
    : options_(options) {
  rig.validate("rig");
  options_.validate();
  // Images beyond the device's limits fail here, before any allocation, for every embedding
  // program (flexvo run checks the same earlier, naming the dataset).
  check_rig_fits_device(ctx, rig, options_.tracker, "rig");
  RigModelOptions mo;
  mo.pan_lambda = options_.pan_lambda;
  // Pair lists are checked against the rig here, so a bad one fails before any frame.
  const auto spec = Impl::pairs_spec(options_, rig.num_cameras());
  parse_pairs(options_.tracking_pairs.empty() ? spec : options_.tracking_pairs, rig.num_cameras(),
              "tracking_pairs");
  parse_pairs(options_.mapping_pairs.empty() ? spec : options_.mapping_pairs, rig.num_cameras(),
              "mapping_pairs");
  // Distorted cameras are undistorted to pinhole once per frame (maps computed here, once);
  // the pipeline only ever sees pinhole cameras. Stereo pairs are not rectified (docs/DESIGN.md).
  Rig pinhole = rig;
  for (int c = 0; c < rig.num_cameras(); ++c) {
    if (rig.cameras[c].model == CameraModel::kPinhole) {
      undistorters_.emplace_back(nullptr);
      continue;
    }
    undistorters_.push_back(std::make_unique<Undistorter>(rig.cameras[c]));
    pinhole.cameras[c] = undistorters_.back()->target();
  }
  pinhole_rig_ = pinhole;
  model_ = make_rig_model(resolve_rig_model(options_.rig_model, rig.num_cameras()), pinhole_rig_, mo);
  impl_ = std::make_unique<Impl>(ctx, pinhole_rig_, options_, *model_, observer);
  impl_->theta_prev = model_->rest_params();
  impl_->theta_kf = impl_->theta_prev;
  impl_->prior = RigPriorFilter(
      model_->rest_params(),
      options_.rig_prior.sigmas_rad(model_->num_params(), "rig_prior.sigma_deg"),
      options_.rig_prior.time_constant_s);
}

Odometry::~Odometry() = default;

void Odometry::finish() {
  impl_->emit_keyframe();
  impl_->has_keyframe = false;
}

OdometryResult Odometry::track(const FrameBundle& bundle, const FrameOracle* oracle) {
  auto& s = *impl_;
  const auto t_start = std::chrono::steady_clock::now();
  if (s.initialised && bundle.timestamp_ns <= s.last_timestamp)
    throw Error("frame " + std::to_string(bundle.index) + ": timestamp " +
                std::to_string(bundle.timestamp_ns) + " ns is not after the previous frame's " +
                std::to_string(s.last_timestamp) + " ns (frames must arrive in time order)");
  OdometryResult r;
  r.timestamp_ns = bundle.timestamp_ns;
  const std::vector<cv::Mat> images = prepare_frame(bundle, r);
  if (!s.initialised) {
    initialise(bundle, images, oracle, r);
  } else {
    const Motion m = estimate_motion(bundle, oracle, r);
    update_map(bundle, images, m, oracle, r);
  }
  s.last_timestamp = bundle.timestamp_ns;
  r.counters["bytes_read_back"] += s.bytes_read;
  s.bytes_read = 0;
  r.keyframe_id = s.keyframe_id;
  r.total_ms = ms_since(t_start);
  if (s.observer) s.observer->on_frame(r);
  return r;
}

std::vector<cv::Mat> Odometry::prepare_frame(const FrameBundle& bundle, OdometryResult& r) {
  auto& s = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  if (bundle.images.size() != undistorters_.size())
    throw Error("frame " + std::to_string(bundle.index) + ": " + std::to_string(bundle.images.size()) +
                " image(s) for a rig of " + std::to_string(undistorters_.size()) + " camera(s)");
  std::vector<cv::Mat> images = bundle.images;
  for (size_t c = 0; c < images.size(); ++c)
    if (undistorters_[c]) images[c] = undistorters_[c]->apply(images[c]);
  s.frame.upload_and_record(s.stream, images);
  s.stream.submit_and_wait();
  double bytes = 0;
  for (const auto& im : images) bytes += double(im.total() * im.elemSize());
  r.counters["bytes_uploaded"] += bytes;
  r.counters["submissions"] += 1;
  r.times.ms["upload"] = ms_since(t0);
  return images;
}

void Odometry::initialise(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                          const FrameOracle* oracle, OdometryResult& r) {
  auto& s = *impl_;
  const bool oracle_pose = oracle && oracle->world_from_rig;
  const bool oracle_theta = oracle && oracle->rig_params;
  const Eigen::Isometry3d world_from_rig =
      oracle_pose ? *oracle->world_from_rig : Eigen::Isometry3d::Identity();
  Eigen::VectorXd theta = oracle_theta ? *oracle->rig_params : model_->rest_params();
  if (!oracle_theta && !Impl::oracle_has_depth(oracle) && options_.calibrate_first_frame)
    theta = calibrate_static_params(s.frame, *model_, s.mapper.pairs().static_pairs, theta);
  const auto t0 = std::chrono::steady_clock::now();
  s.make_first_keyframe(theta, oracle);
  s.add_mapper_counters(r);  // the first static stereo
  s.start_keyframe(bundle, images, world_from_rig, theta, ++s.keyframe_id);
  r.times.ms["map"] = ms_since(t0);
  ++keyframe_count_;
  s.initialised = true;
  s.world_prev = s.world_prev2 = world_from_rig;
  s.theta_prev = theta;
  s.prior.reset(theta);
  r.status = OdometryStatus::kInitialising;
  r.world_from_rig = world_from_rig;
  r.rig_params = theta;
  r.rig_params_sigma = s.prior.covariance().diagonal().cwiseSqrt();
  r.is_keyframe = true;
  r.valid_share = 1.0;
}

Odometry::Motion Odometry::estimate_motion(const FrameBundle& bundle, const FrameOracle* oracle,
                                           OdometryResult& r) {
  auto& s = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  const bool oracle_theta = oracle && oracle->rig_params;
  Motion m;
  const double dt = double(bundle.timestamp_ns - s.last_timestamp) * 1e-9;
  if (oracle && oracle->world_from_rig) {
    m.world_from_rig = *oracle->world_from_rig;
    m.theta = oracle_theta ? *oracle->rig_params : s.theta_prev;
    m.rigf_from_rigk = m.world_from_rig.inverse() * s.world_from_kf;
    r.valid_share = 1.0;
    r.status = OdometryStatus::kOk;
    r.rig_params_sigma = Eigen::VectorXd::Zero(m.theta.size());
  } else {
    const RigPrior prior = s.prior.predict(dt);
    const RigPrior* use_prior = s.prior.enabled() ? &prior : nullptr;
    const Eigen::Isometry3d guess =
        constant_velocity_guess(s.world_prev2, s.world_prev, s.world_from_kf);
    TrackResult tr = s.tracker.track(s.frame, guess, s.theta_prev, use_prior);
    int tracks = 1;
    double points = tr.points_evaluated, submissions = tr.submissions, dispatches = tr.dispatches;
    const double ref_rms = s.reference_rms();
    auto suspect = [&](const TrackResult& t) {
      return options_.suspect_rms_ratio > 0 && std::isfinite(ref_rms) &&
             t.residual_rms > options_.suspect_rms_ratio * ref_rms;
    };
    auto account = [&](const TrackResult& t) {
      ++tracks;
      points += t.points_evaluated;
      submissions += t.submissions;
      dispatches += t.dispatches;
    };
    if ((tr.status != TrackStatus::kOk || suspect(tr)) && options_.retry_level >= 0 &&
        options_.retry_level < s.frame.num_levels() - 1) {
      // The guess is usually close (constant velocity); what goes wrong is the coarsest
      // levels pulling it into another basin. The same guess again from a finer level:
      TrackResult alt = s.tracker.track(s.frame, guess, s.theta_prev, use_prior, options_.retry_level);
      account(alt);
      if (Impl::better(alt, tr)) tr = std::move(alt);
    }
    if ((tr.status != TrackStatus::kOk || suspect(tr)) && options_.max_hypotheses > 0) {
      // A weak, lost or suspect result from the constant-velocity guess may be a wrong basin (a
      // turn that starts from rest, a sudden stop, a double step on a repetitive facade): score
      // other starting points on a coarse level, track the best in full and keep the best
      // result (DSO's recovery idea).
      TrackResult scoring;
      const auto starts = s.best_hypotheses(guess, s.theta_prev, options_.max_hypotheses,
                                            options_.hypothesis_angle_deg, scoring);
      points += scoring.points_evaluated;
      submissions += scoring.submissions;
      dispatches += scoring.dispatches;
      for (const auto& start : starts) {
        TrackResult alt = s.tracker.track(s.frame, start, s.theta_prev, use_prior);
        account(alt);
        if (Impl::better(alt, tr)) tr = std::move(alt);
        if (tr.status == TrackStatus::kOk && !suspect(tr)) break;
      }
    }
    m.rigf_from_rigk = tr.rigf_from_rigk;
    m.theta = oracle_theta ? *oracle->rig_params : tr.theta;
    r.iterations = tr.iterations;
    r.residual_rms = tr.residual_rms;
    r.valid_share = tr.valid_share;
    r.brightness = tr.brightness;
    r.counters["track_points_evaluated"] = points;
    r.counters["track_hypotheses"] = tracks;
    r.counters["submissions"] += submissions;
    r.counters["dispatches"] += dispatches;
    for (size_t l = 0; l < tr.iterations_per_level.size(); ++l)
      r.counters["lm_iterations_level" + std::to_string(l)] = tr.iterations_per_level[l];
    m.lost = tr.status == TrackStatus::kLost || !finite_pose(tr.rigf_from_rigk) || !m.theta.allFinite();
    // A diverged solution: the rig moved farther in one frame than the keyframe's mean scene
    // depth (scale-free step > 1), or a rig parameter ran away from rest (beyond
    // rig_prior.max_sigmas of its prior, or 20 deg). The step is taken from the previous frame,
    // not from the keyframe, so the bound does not depend on how far the keyframe lies behind.
    const double jump =
        (s.world_prev.inverse() * s.world_from_kf * tr.rigf_from_rigk.inverse()).translation().norm() *
        s.mean_idepth;
    m.lost = m.lost || !(jump <= 1.0) ||
             (m.theta.size() && !(m.theta.cwiseAbs().maxCoeff() <= 20 * M_PI / 180)) ||
             s.prior.max_sigmas_from_rest(m.theta) > options_.rig_prior.max_sigmas;
    m.suspect = suspect(tr);
    r.status = tr.status == TrackStatus::kWeak || m.suspect ? OdometryStatus::kWeak
                                                             : OdometryStatus::kOk;
    r.counters["track_suspect"] = m.suspect ? 1 : 0;
    if (!m.lost) s.remember_rms(tr.residual_rms);
    if (m.lost) {
      // Never return a NaN pose: continue from the constant-velocity prediction.
      m.rigf_from_rigk = guess;
      m.theta = s.theta_prev;
      s.prior.reset(m.theta);
    } else if (m.suspect) {
      // No start found a residual near the recent frames': the measurement is rejected (as a
      // filter gates an outlier) and the frame keeps the constant-velocity prediction, so that
      // neither its pose nor the next frame's guess carries a wrong basin.
      m.rigf_from_rigk = guess;
      m.theta = s.theta_prev;
    } else if (!oracle_theta) {
      s.prior.update(m.theta, tr.theta_covariance);
    }
    r.rig_params_sigma = s.prior.covariance().diagonal().cwiseSqrt();
    m.world_from_rig = normalized(s.world_from_kf * m.rigf_from_rigk.inverse());
  }
  r.times.ms["track"] = ms_since(t0);
  ++s.frames_since_kf;
  return m;
}

void Odometry::settle_initial_pan(Motion& m, OdometryResult& r) {
  auto& s = *impl_;
  s.pan_settled = true;
  const auto names = model_->param_names();
  const auto it = std::find(names.begin(), names.end(), "pan");
  if (it == names.end() || options_.initial_pan_range_deg <= 0 ||
      s.mapper.pairs().static_pairs.empty())
    return;
  const int ip = int(it - names.begin());
  // The first keyframe's frame again (its images are kept for the observer); only this step
  // needs it, so it lives here.
  GpuFrame key(s.ctx, s.ops, s.rig, s.frame.num_levels());
  key.upload_and_record(s.stream, s.pending.images);
  s.stream.submit_and_wait();
  const Eigen::VectorXd theta_kf0 = s.theta_kf;
  // theta of the current frame relative to the keyframe's is kept while the keyframe's pan moves.
  const Eigen::VectorXd dtheta = m.theta - theta_kf0;
  auto with_pan = [&](double pan_offset) {
    Eigen::VectorXd th = theta_kf0;
    th[ip] += pan_offset;
    return th;
  };
  auto static_stereo = [&](const Eigen::VectorXd& th) {
    s.mapper.initialise(key, s.cam_from_rig(th));
    s.add_mapper_counters(r);
    return s.mapper_depth();
  };
  auto track_with = [&](const Eigen::VectorXd& th, const std::vector<cv::Mat>& depth) {
    s.tracker.set_keyframe(key, depth, th);
    TrackResult tr = s.tracker.track(s.frame, m.rigf_from_rigk, th + dtheta, nullptr);
    r.counters["initial_pan_candidates"] += 1;
    r.counters["track_points_evaluated"] += tr.points_evaluated;
    r.counters["submissions"] += tr.submissions;
    r.counters["dispatches"] += tr.dispatches;
    return tr;
  };
  auto score = [](const TrackResult& tr) {
    return tr.status == TrackStatus::kLost ? INFINITY : tr.residual_rms;
  };
  // Static stereo once at the current pan; a pan change only rotates each camera about its
  // centre, so the matched pixel pairs stay and the coarse candidates re-triangulate them
  // (exact for the match, on the host, far cheaper than a search per candidate).
  const std::vector<cv::Mat> depth0 = static_stereo(theta_kf0);
  // Coarse grid: re-triangulated depth. Fine grid (a fifth of the step, +-2 points around the
  // coarse best): static stereo searched again, which the re-triangulation only approximates
  // (regularisation and range clipping are not pan-invariant). Then a parabola.
  auto coarse = [&](double pan_offset) {
    const Eigen::VectorXd th = with_pan(pan_offset);
    return score(track_with(th, s.retriangulate(depth0, theta_kf0, th)));
  };
  auto searched = [&](double pan_offset) {
    const Eigen::VectorXd th = with_pan(pan_offset);
    return score(track_with(th, static_stereo(th)));
  };
  const double step = options_.initial_pan_step_deg * M_PI / 180.0;
  const int n = std::max(1, int(std::floor(options_.initial_pan_range_deg / options_.initial_pan_step_deg + 1e-9)));
  std::vector<double> offsets, energy;
  for (int i = -n; i <= n; ++i) {
    offsets.push_back(i * step);
    energy.push_back(coarse(i * step));
  }
  int b = int(std::min_element(energy.begin(), energy.end()) - energy.begin());
  const double fine = step / 5;
  std::vector<double> fo, fe;
  for (int i = -2; i <= 2; ++i) {
    fo.push_back(offsets[b] + i * fine);
    fe.push_back(searched(offsets[b] + i * fine));
  }
  b = int(std::min_element(fe.begin(), fe.end()) - fe.begin());
  // A minimum at an end of the fine grid: extend the grid that way (a few steps at most).
  for (int extra = 0; extra < 4 && (b == 0 || b + 1 == int(fe.size())) && std::isfinite(fe[b]); ++extra) {
    if (b == 0) {
      fo.insert(fo.begin(), fo.front() - fine);
      fe.insert(fe.begin(), searched(fo.front()));
    } else {
      fo.push_back(fo.back() + fine);
      fe.push_back(searched(fo.back()));
    }
    b = int(std::min_element(fe.begin(), fe.end()) - fe.begin());
  }
  double best = fo[b];
  if (b > 0 && b + 1 < int(fe.size()) && std::isfinite(fe[b - 1]) && std::isfinite(fe[b + 1])) {
    const double den = fe[b - 1] - 2 * fe[b] + fe[b + 1];
    if (den > 0) best += std::clamp(0.5 * (fe[b - 1] - fe[b + 1]) / den, -0.5, 0.5) * fine;
  }
  if (!std::isfinite(fe[b])) best = 0.0;  // nothing tracked: keep the calibration's pan
  const Eigen::VectorXd th = with_pan(best);
  const std::vector<cv::Mat> depth = static_stereo(th);
  const TrackResult tr = track_with(th, depth);
  s.theta_kf = th;
  s.pending.rig_params = th;
  s.pending.cam_from_rig = s.cam_from_rig(th);
  s.mean_idepth = s.mean_inverse_depth(depth);
  m.rigf_from_rigk = tr.rigf_from_rigk;
  m.theta = tr.theta;
  m.world_from_rig = normalized(s.world_from_kf * m.rigf_from_rigk.inverse());
  s.prior.reset(m.theta);
  r.residual_rms = tr.residual_rms;
  r.valid_share = tr.valid_share;
  r.counters["initial_pan_deg"] = best * 180.0 / M_PI;
}

void Odometry::update_map(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                          const Motion& m_in, const FrameOracle* oracle, OdometryResult& r) {
  auto& s = *impl_;
  Motion m = m_in;
  const auto t0 = std::chrono::steady_clock::now();
  const bool oracle_depth = Impl::oracle_has_depth(oracle);
  if (m.lost) {
    // Re-initialise from static stereo (or random depth) at the current frame.
    s.emit_keyframe();
    s.make_first_keyframe(m.theta, nullptr);
    s.add_mapper_counters(r);
    s.start_keyframe(bundle, images, m.world_from_rig, m.theta, ++s.keyframe_id);
    ++keyframe_count_;
    r.status = OdometryStatus::kReinitialised;
    r.is_keyframe = true;
  } else if (m.suspect ||
             (r.status == OdometryStatus::kWeak && r.residual_rms > options_.tracker.ok_rms)) {
    // A frame weak by its residual neither refines depth nor becomes a keyframe: its pose may
    // be a wrong basin, and depth triangulated from it would bake the error into the map. (A
    // frame weak only by its valid share has a sound pose and little overlap left: it goes on
    // to the keyframe decision, whose min_valid_share makes it the next keyframe.)
  } else {
    const Eigen::Isometry3d& T = m.rigf_from_rigk;
    const double dist = T.translation().norm() * s.mean_idepth;
    const double angle = Eigen::AngleAxisd(T.rotation()).angle() * 180.0 / M_PI;
    const bool new_kf = dist > options_.keyframe.distance ||
                        angle > options_.keyframe.angle_deg ||
                        r.valid_share < options_.keyframe.min_valid_share ||
                        s.frames_since_kf >= options_.keyframe.max_frames;
    if (new_kf && !s.pan_settled && !oracle) settle_initial_pan(m, r);
    const auto cfr = s.cam_from_rig(m.theta);
    if (new_kf) {
      s.emit_keyframe();
      if (oracle_depth) {
        s.mapper.set_keyframe(s.frame, cfr);
        s.set_oracle_depth(oracle->inverse_depth);
      } else {
        s.mapper.propagate_to(s.frame, m.rigf_from_rigk, cfr);
      }
      s.start_keyframe(bundle, images, m.world_from_rig, m.theta, ++s.keyframe_id);
      ++keyframe_count_;
      r.is_keyframe = true;
    } else if (!oracle_depth) {
      s.mapper.update(s.frame, m.rigf_from_rigk, cfr);
    }
    s.add_mapper_counters(r);
  }
  r.times.ms["map"] = ms_since(t0);
  // After a re-initialisation the velocity that led to the loss is not trusted: the next frame
  // starts without one (zero motion plus the hypotheses).
  s.world_prev2 = m.lost ? m.world_from_rig : s.world_prev;
  s.world_prev = m.world_from_rig;
  s.theta_prev = m.theta;
  r.world_from_rig = m.world_from_rig;
  r.rig_params = m.theta;
}

}  // namespace flexvo
