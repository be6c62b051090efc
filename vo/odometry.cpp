// The odometry pipeline of docs/DESIGN.md: initialise from static stereo, track every frame against
// the keyframe, then either refine the keyframe's depth or propagate it to a new keyframe.
#include "vo/odometry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <optional>
#include <random>

#include <opencv2/imgproc.hpp>

#include "rigs/camera.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "runtime/image_ops.h"
#include "runtime/stream.h"
#include "vo/device_limits.h"
#include "vo/feature_start.h"
#include "vo/first_frame_calibration.h"
#include "vo/frame.h"
#include "vo/keyframe_points.h"

namespace flexvo {
namespace {

// options.pairs with "auto" resolved for a rig of n cameras.
std::string pairs_spec_of(const OdometryOptions& o, int n) {
  if (o.pairs != "auto") return o.pairs;
  return n > 1 ? "all+S" : "L2L";
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool finite_pose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

std::string resolve_rig_model(const std::string& name, int cameras) {
  if (name != "auto") return name;
  return cameras == 2 ? "stereo3" : "rigid";
}

// What an oracle gives for a frame (none where it is nullptr): the one place that asks.
struct OracleFields {
  bool pose = false, theta = false, depth = false;
};
OracleFields oracle_fields(const FrameOracle* oracle) {
  if (!oracle) return {};
  return {oracle->world_from_rig.has_value(), oracle->rig_params.has_value(),
          !oracle->inverse_depth.empty()};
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

// All of the odometry's state, and the steps of track().
struct Odometry::Impl {
  Impl(vk::Context& c, Rig pinhole, const OdometryOptions& o, std::unique_ptr<RigModel> m,
       std::vector<std::unique_ptr<Undistorter>> u, std::vector<cv::Size> sizes,
       OdometryObserver* obs)
      : ctx(c),
        rig(std::move(pinhole)),
        options(o),
        model(std::move(m)),
        undistorters(std::move(u)),
        input_sizes(std::move(sizes)),
        observer(obs),
        ops(c),
        frame(c, ops, rig, usable_levels(rig, o.pyramid_levels)),
        stream(c),
        tracker(c, rig, *model, tracker_options(o, rig)),
        mapper(c, rig, mapper_options(o, rig.num_cameras())),
        rng(o.seed) {
    theta_prev = model->rest_params();
    theta_kf = theta_prev;
    // The frame cameras that tracking and the updates between keyframes read; the others are
    // uploaded only when the frame becomes a keyframe.
    std::vector<bool> read(rig.num_cameras(), false);
    for (const auto& pr : tracker.pairs()) read[pr.frame_cam] = true;
    for (const auto& pr : mapper.pairs().dynamic_pairs) read[pr.frame_cam] = true;
    if (std::find(read.begin(), read.end(), false) != read.end()) tracked_cams = read;
    prior = RigPriorFilter(model->rest_params(),
                           options.rig_prior.sigmas_rad(model->num_params(), "rig_prior.sigma_deg"),
                           options.rig_prior.time_constant_s);
  }

  // One frame's motion estimate (tracked or from the oracle).
  struct Motion {
    Eigen::Isometry3d world_from_rig = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d rigf_from_rigk = Eigen::Isometry3d::Identity();
    Eigen::VectorXd theta;
    bool lost = false;
    bool suspect = false;  // residual far above the recent frames' (suspect_rms_ratio)
    bool runaway = false;  // lost because a rig parameter left its plausible range
    // residual above keyframe.rms_ratio times the recent frames' median: the keyframe has grown
    // stale (never without recent frames).
    bool stale = false;
  };
  // What the map does with a tracked frame (decide_keyframe).
  enum class MapStep { kReinitialise, kNone, kRefine, kNewKeyframe };

  // The steps of track(), in order.
  std::vector<cv::Mat> prepare_frame(const FrameBundle& bundle, OdometryResult& r);
  void initialise(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                  const FrameOracle* oracle, OdometryResult& r);
  Motion estimate_motion(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                         const FrameOracle* oracle, OdometryResult& r);
  MapStep decide_keyframe(const Motion& m, const OdometryResult& r) const;
  void update_map(const FrameBundle& bundle, const std::vector<cv::Mat>& images, MapStep step,
                  const Motion& m, const FrameOracle* oracle, OdometryResult& r);
  void emit(const FrameBundle& bundle, std::chrono::steady_clock::time_point t_start,
            OdometryResult& r);
  // The first keyframe's pan from temporal consistency (see initial_pan_range_deg); updates m.
  // True when it settled, and the keyframe's depth is then static stereo at the settled pan.
  bool settle_initial_pan(Motion& m, OdometryResult& r);
  // After a first settling: the keyframe may stay for the second look (initial_pan_second_distance):
  // no turn, low overlap or age replaces it, and the next frame is expected within
  // keyframe.far_distance.
  bool keep_for_second_look(const Motion& m, const OdometryResult& r) const;
  // The keyframe rules besides distance and a stale residual: a turn beyond keyframe.angle_deg,
  // a valid share below min_valid_share, max_frames reached.
  bool turn_overlap_or_age(const Motion& m, const OdometryResult& r) const;

  // Pyramid levels whose coarsest image is still >= 10 px in its smaller dimension for every
  // camera (docs/decisions.md, "Pyramid levels").
  static int usable_levels(const Rig& rig, int max_levels) {
    int levels = max_levels;
    for (const auto& cam : rig.cameras)
      while (levels > 1 && (std::min(cam.width, cam.height) >> (levels - 1)) < 10) --levels;
    return levels;
  }
  static TrackerOptions tracker_options(const OdometryOptions& o, const Rig& r) {
    const int n = r.num_cameras();
    TrackerOptions t = o.tracker;
    std::string spec = o.tracking_pairs.empty() ? pairs_spec_of(o, n) : o.tracking_pairs;
    t.tracking_pairs = spec;
    t.levels = std::min(t.levels, usable_levels(r, o.pyramid_levels));
    return t;
  }
  static MapperOptions mapper_options(const OdometryOptions& o, int n) {
    MapperOptions m = o.mapper;
    m.pairs = o.mapping_pairs.empty() ? pairs_spec_of(o, n) : o.mapping_pairs;
    return m;
  }

  // The mapper's work of its last call: counters, and GPU ms per stage as "map.<stage>" (summed
  // over the calls of one frame; absent where the queue has no timestamps).
  void add_mapper_counters(OdometryResult& r) const {
    for (const auto& [name, value] : mapper.counters()) r.counters[name] += value;
    for (const auto& st : mapper.stage_times())
      if (std::isfinite(st.gpu_ms)) r.times.ms["map." + st.name] += st.gpu_ms;
  }

  // Every camera's focal length in pixels at full resolution (what fit_static_params weighs by).
  std::vector<double> focal_lengths() const {
    std::vector<double> fx;
    for (int c = 0; c < frame.num_cameras(); ++c) fx.push_back(frame.intrinsics(c)[0].fx);
    return fx;
  }

  // Pyramid levels the tracker descends (0 .. tracker_levels() - 1).
  int tracker_levels() const { return std::min(tracker.options().levels, frame.num_levels()); }
  // retry_level names a pyramid level below the coarsest (-1 or a level beyond: no retries).
  bool can_retry() const {
    return options.retry_level >= 0 && options.retry_level < frame.num_levels() - 1;
  }

  // Whether a second result should replace a first one that may well be right: a better status,
  // or the same status and a residual more than 1% lower (two descents into one basin end
  // within rounding of each other, and the first is then kept as it was).
  static bool clearly_better(const TrackResult& a, const TrackResult& b) {
    return a.status != b.status ? better(a, b) : a.residual_rms < 0.99 * b.residual_rms;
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
    const int coarse = std::max(0, tracker_levels() - 2);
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
      const Eigen::Isometry3d T0 =
          model->cam_from_rig(j, th0) * model->cam_from_rig(i, th0).inverse();
      const Eigen::Isometry3d Tp =
          model->cam_from_rig(j, th) * model->cam_from_rig(i, th).inverse();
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
    for (int c = 0; c < rig.num_cameras(); ++c) out.push_back(model->cam_from_rig(c, theta));
    return out;
  }

  // The keyframe depth the tracker takes: inverse depth and its variance per camera.
  struct DepthMaps {
    std::vector<cv::Mat> idepth, var;
  };
  DepthMaps mapper_depth() {
    DepthMaps d;
    for (int c = 0; c < rig.num_cameras(); ++c) {
      cv::Mat idepth, var;
      mapper.depth_and_variance(c, &idepth, &var);
      d.idepth.push_back(idepth);
      d.var.push_back(var);
      bytes_read += double(idepth.total()) * sizeof(gpu::DepthState);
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

  // The rig parameters a new map starts from: rest, fitted to the current frame's static pairs
  // when calibrate_first_frame is on (the first frame, and a re-initialisation after a runaway).
  // Its wall time is the frame's stage "calibrate".
  Eigen::VectorXd calibrated_rest_params(OdometryResult& r) {
    const Eigen::VectorXd rest = model->rest_params();
    if (!options.calibrate_first_frame || model->num_params() == 0) return rest;
    const auto t0 = std::chrono::steady_clock::now();
    // Built for this call and released after it: it runs once per map, and its pipeline and
    // buffers would otherwise stay resident for the whole run.
    StaticPairMatcher matcher(ctx);
    calib_matches = matcher.match(frame, *model, mapper.pairs().static_pairs, rest);
    calib_keyframe_id = keyframe_id + 1;  // the keyframe made from this frame next
    const auto fl = focal_lengths();
    Eigen::VectorXd theta = fit_static_params(calib_matches, *model, fl, rest);
    // The matches are searched in a band of +-STEREO_MATCH_BAND px about the rest epipolar
    // lines. Where the fit moves the lines across by half the band or more, the band has likely
    // clipped the matches of a rig bent further, and the fit, pulled towards the ones it kept,
    // falls short: held-out flex-3deg seed 1 at its 512x512 (roll -2.23, tilt 2.66 deg at frame
    // 0: about 12 px across at its focal length of 256 px) fitted roll -1.52, tilt 2.11 from 70
    // matches. So the patches are matched again about the fitted lines and fitted again (seed 1:
    // 103 matches, roll -2.25, tilt 2.66), while the fit moves the lines by half the band
    // (docs/decisions.md, "First-frame calibration").
    // At most two passes more. Every rig parameter is a rotation (pan, which moves matches
    // along the lines, is not fitted), so a change moves the lines by at most about f * angle.
    const double f = *std::max_element(fl.begin(), fl.end());
    Eigen::VectorXd centre = rest;
    for (int pass = 1;
         pass < 3 && f * (theta - centre).cwiseAbs().maxCoeff() >= 0.5 * STEREO_MATCH_BAND;
         ++pass) {
      centre = theta;
      calib_matches = matcher.match(frame, *model, mapper.pairs().static_pairs, centre);
      theta = fit_static_params(calib_matches, *model, fl, centre);
      r.counters["submissions"] += 1;
    }
    r.counters["submissions"] += 1;
    r.times.ms["calibrate"] += ms_since(t0);
    return theta;
  }

  void make_first_keyframe(const Eigen::VectorXd& theta, const FrameOracle* oracle) {
    first_of_map = true;
    const auto cfr = cam_from_rig(theta);
    if (oracle_fields(oracle).depth) {
      mapper.set_keyframe(frame, cfr);
      set_oracle_depth(oracle->inverse_depth);
    } else if (mapper.pairs().static_pairs.empty()) {
      mapper.set_keyframe(frame, cfr);
      random_initialise();
    } else {
      mapper.initialise(frame, cfr);
      keep_first_static = settling_ahead(oracle);
    }
  }

  void set_oracle_depth(const std::vector<cv::Mat>& given) {
    // Given at the input size; with image_scale the nearest sample of the processing size
    // (mapper.set_depth checks the sizes).
    std::vector<cv::Mat> depth, var;
    for (size_t c = 0; c < given.size(); ++c) {
      depth.push_back(given[c]);
      if (options.image_scale != 1.0 && c < input_sizes.size() &&
          given[c].size() == input_sizes[c])
        cv::resize(given[c], depth.back(),
                   cv::Size(rig.cameras[c].width, rig.cameras[c].height), 0, 0, cv::INTER_NEAREST);
    }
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
      cv::Mat idepth, var;
      mapper.depth_and_variance(c, &idepth, &var);
      e.inverse_depth.push_back(idepth);
      e.variance.push_back(var);
      bytes_read += double(var.total()) * sizeof(gpu::DepthState);
    }
    observer->on_keyframe(e);
  }

  // The tracker, the feature start and the keyframe distance take the mapper's depth of `key`
  // (with its variances); returned for the caller.
  DepthMaps track_against_mapper_depth(const GpuFrame& key, const Eigen::VectorXd& theta) {
    const DepthMaps depth = mapper_depth();
    tracker.set_keyframe(key, depth.idepth, theta, depth.var);
    set_feature_keyframe(depth.idepth[0]);
    mean_idepth = mean_inverse_depth(depth.idepth);
    return depth;
  }

  void start_keyframe(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                      const Eigen::Isometry3d& world_from_rig,
                      const Eigen::VectorXd& theta, int id) {
    const DepthMaps depth = track_against_mapper_depth(frame, theta);
    // A map's first keyframe is static stereo alone; its pan settling scores the current pan
    // with that depth again, so it is kept (shared, not copied) until the settling.
    first_static = first_of_map && keep_first_static ? depth : DepthMaps{};
    keep_first_static = false;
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
  Rig rig;  // as the pipeline sees it: distorted cameras replaced by their pinhole targets
  OdometryOptions options;
  std::unique_ptr<RigModel> model;
  std::vector<std::unique_ptr<Undistorter>> undistorters;  // per camera, null for pinhole
  std::vector<cv::Size> input_sizes;  // per camera, of the images given (before image_scale)
  OdometryObserver* observer;
  vk::ImageOps ops;
  GpuFrame frame;
  // The frame cameras read between keyframes when they are not all (empty: all of them).
  std::vector<bool> tracked_cams;
  vk::Stream stream;
  Tracker tracker;
  Mapper mapper;
  std::mt19937 rng;
  RigPriorFilter prior;
  // The first-frame calibration's matches and the keyframe made from that frame: its pan
  // settling fits the other rig parameters again at each candidate pan.
  std::vector<StereoMatch> calib_matches;
  int calib_keyframe_id = -1;
  bool pan_settled = false;  // settle_initial_pan ran (or does not apply)
  int pan_looks = 0;          // settlings of the current map's first keyframe so far
  // A tracking pair between two cameras: the frame's own rig parameters are seen by tracking
  // (with camera-to-same-camera pairs alone no pair sees them, docs/decisions.md, "Rig-parameter
  // prior"), which is where the second look pays (docs/decisions.md, "Initial pan").
  bool tracks_across_cameras() const {
    for (const auto& pr : tracker.pairs())
      if (pr.key_cam != pr.frame_cam) return true;
    return false;
  }
  // The first settling of a map's first keyframe is done and the second look is ahead
  // (initial_pan_second_distance): the keyframe stays and its frames stay provisional.
  bool second_look_ahead() const {
    return !pan_settled && first_of_map && pan_looks == 1;
  }
  // The static stereo of the current keyframe when it is its map's first, kept by start_keyframe
  // (and dropped by the next one) when make_first_keyframe ran it and a pan settling is ahead
  // (keep_first_static): the settling's candidate at the keyframe's own pan is that depth.
  DepthMaps first_static;
  // The feature start (vo/feature_start.h) against the keyframe's camera 0: its depth as the
  // tracker has it, and its corners, found when a frame first needs them.
  cv::Mat feature_idepth;
  std::optional<FeatureKeyframe> feature_kf;
  void set_feature_keyframe(const cv::Mat& idepth0) {
    feature_idepth = idepth0;
    feature_kf.reset();
  }
  // The frame's motion from the feature start, or nothing (off, no match, no depth).
  std::optional<Eigen::Isometry3d> feature_guess(const cv::Mat& image0) {
    if (!options.feature_start || feature_idepth.empty() || pending.images.empty()) return {};
    if (!feature_kf)
      feature_kf.emplace(pending.images[0], feature_idepth, rig.cameras[0], FeatureStartOptions{});
    const FeatureStart f = feature_kf->locate(image0);
    if (!f.ok) return {};
    // rigf_from_rigk = cam_from_rig(0, theta_f)^-1 * camf_from_camk * cam_from_rig(0, theta_k)
    return normalized(model->cam_from_rig(0, theta_prev).inverse() * f.camf_from_camk *
                      model->cam_from_rig(0, theta_kf));
  }
  bool keep_first_static = false;
  // The frames tracked against the map's first keyframe while its pan is unsettled
  // (OdometryResult::provisional), oldest first: what the settling tracks again.
  struct ProvisionalFrame {
    // The map's first keyframe's own frame: its pose is the map's origin and stays, its rig
    // parameters are the keyframe's, which the settling sets (no images, no re-tracking).
    bool keyframe = false;
    std::vector<cv::Mat> images;  // as uploaded (prepared), cloned
    RevisedEstimate reported;     // as the frame's result gave it
    Eigen::Isometry3d rigf_from_rigk = Eigen::Isometry3d::Identity();
    double residual_rms = 0.0;    // of that result (a re-tracking's, once one is kept)
  };
  // Keeps this frame for the settling when one is ahead (r.provisional).
  void keep_provisional(const std::vector<cv::Mat>& images, const Eigen::Isometry3d& world_from_rig,
                        const Eigen::Isometry3d& rigf_from_rigk, const Eigen::VectorXd& theta,
                        const FrameOracle* oracle, OdometryResult& r) {
    if (!settling_ahead(oracle)) return;
    ProvisionalFrame p;
    p.keyframe = r.is_keyframe;
    if (!p.keyframe)
      for (const auto& im : images) p.images.push_back(im.clone());
    p.reported.timestamp_ns = r.timestamp_ns;
    p.reported.world_from_rig = world_from_rig;
    p.reported.rig_params = theta;
    p.reported.rig_params_sigma = r.rig_params_sigma;
    p.rigf_from_rigk = rigf_from_rigk;
    p.residual_rms = r.residual_rms;
    provisional_frames.push_back(std::move(p));
    r.provisional = true;
    if (int(provisional_frames.size()) > OdometryResult::kMaxProvisionalFrames) {
      r.revised.push_back(provisional_frames.front().reported);
      provisional_frames.pop_front();
    }
  }
  std::deque<ProvisionalFrame> provisional_frames;
  // Lists every provisional frame in r.revised as it was reported.
  void confirm_provisional(OdometryResult& r) {
    for (auto& p : provisional_frames) r.revised.push_back(p.reported);
    provisional_frames.clear();
  }
  // The pan settling will run at this map's next keyframe (settle_initial_pan's conditions).
  bool settling_ahead(const FrameOracle* oracle) const {
    if (pan_settled || oracle || options.initial_pan_range_deg <= 0 ||
        mapper.pairs().static_pairs.empty())
      return false;
    return model->pan_direction().size() > 0;
  }
  int keyframes_since_pan = 0;  // keyframes made since settle_initial_pan last ran
  double bytes_read = 0;  // device-to-host bytes of keyframe maps since the last frame's report

  bool has_keyframe = false;
  bool initialised = false;
  KeyframeEvent pending;
  Eigen::Isometry3d world_from_kf = Eigen::Isometry3d::Identity();
  Eigen::VectorXd theta_kf, theta_prev;
  Eigen::Isometry3d world_prev = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d world_prev2 = Eigen::Isometry3d::Identity();
  bool velocity_known = false;  // world_prev2 -> world_prev is a tracked step (not a start)
  int frames_since_kf = 0;
  bool first_of_map = true;  // the keyframe tracked against is its map's first (keyframe.first_distance)
  // residual_rms of the last tracked frames (not lost), newest last: the reference of
  // suspect_rms_ratio, from two of them on (of two, the larger), so that a map's third frame can
  // be suspect (street-drive at 5 Hz: frame 3 at 2.2 times frame 2's residual had converged to
  // half its step; docs/decisions.md, "Wrong basins").
  std::deque<double> recent_rms;
  double reference_rms() const {
    if (recent_rms.size() < 2) return std::numeric_limits<double>::quiet_NaN();
    std::vector<double> v(recent_rms.begin(), recent_rms.end());
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
  // A residual suspect against a reference residual: above suspect_rms_ratio times it (a
  // residual that is not a number is suspect; 0 turns this off, as does a reference that is not
  // positive).
  bool suspect_against(double rms, double reference) const {
    return options.suspect_rms_ratio > 0 && reference > 0 &&
           !(rms <= options.suspect_rms_ratio * reference);
  }
  void remember_rms(double rms) {
    recent_rms.push_back(rms);
    if (recent_rms.size() > 9) recent_rms.pop_front();
  }
  double mean_idepth = 1.0;
  // A tracked motion (rig of the frame from rig of the keyframe) whose position lies farther
  // than kMaxStepChange of the mean scene depth from the constant-velocity prediction's: no
  // vehicle changes its step by a tenth of the scene depth between two frames (a car at 10 Hz
  // in a street of 14 m mean depth: 1.4 m), while a direct tracker pulled by distorted depth
  // does (paper-720p seed 11: 3 m; docs/decisions.md, "Initial pan"). Never without a velocity.
  static constexpr double kMaxStepChange = 0.1;
  // A frame without velocity: a direct result whose rotation lies farther than this from the
  // corners' PnP, where the feature start's result lies within it, is another basin. A RANSAC
  // PnP over dozens of inliers has the rotation to a fraction of a degree; where the direct
  // result is right, the feature start tracks into the same basin (frame 1 of real KITTI 06 and
  // of street-drive seeds 7 and 10: the same pose to rounding), and a wrong basin lies degrees
  // away (docs/decisions.md, "Held-out street drives").
  static constexpr double kFeatureAgreeDeg = 5.0;
  // The angle of the rotation between two poses, degrees.
  static double rotation_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
  }
  // The constant-velocity prediction of this frame's motion from the keyframe.
  Eigen::Isometry3d prediction() const {
    return constant_velocity_guess(world_prev2, world_prev, world_from_kf);
  }
  // Two motions (frame from keyframe) whose positions lie farther apart than kMaxStepChange of
  // the mean scene depth (or are not finite).
  bool far_apart(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) const {
    const Eigen::Vector3d d = a.inverse().translation() - b.inverse().translation();
    return !(d.norm() * mean_idepth <= kMaxStepChange);
  }
  // A pan settling's tracking that ends turned farther than this from its start came out of the
  // start's basin: a pan change rescales the keyframe's depth, it does not turn the frame, and no
  // vehicle changes its rate of turn by 5 deg between two frames (a car turning at 3 deg per frame
  // that stops turning: 3 deg). The coarsest levels do turn it (the settling's candidates of
  // held-out paper-720p seed 20: 5-15 deg from a start 0.05 deg from the prediction;
  // docs/decisions.md, "Standing still").
  static constexpr double kMaxTurnChangeDeg = 5.0;
  bool far_from_prediction(const Eigen::Isometry3d& rigf_from_rigk) const {
    return velocity_known && far_apart(rigf_from_rigk, prediction());
  }
  // far_apart for a motion tracked against depth whose scale changed since `reference` was
  // tracked: a pan settling changes the keyframe's depth scale, and with it each motion from the
  // keyframe, along its direction and (through the rig's rotation) across it. Far: the component
  // along the reference is not the reference rescaled by a factor in [lo, hi], or the rest lies
  // beyond kMaxStepChange plus `across` times the reference's length (in mean scene depths). A
  // reference of no length: far_apart (docs/decisions.md, "Initial pan").
  bool far_apart_rescaled(const Eigen::Isometry3d& a, const Eigen::Isometry3d& reference,
                          double lo, double hi, double across) const {
    const Eigen::Vector3d pa = a.inverse().translation(), pr = reference.inverse().translation();
    const double length = pr.norm() * mean_idepth;
    if (!(length > 1e-3)) return far_apart(a, reference);
    const double s = pa.dot(pr) / pr.squaredNorm();
    if (!(s >= lo && s <= hi)) return true;
    return !((pa - s * pr).norm() * mean_idepth <= kMaxStepChange + across * length);
  }
  // A rig parameter beyond 20 deg, or beyond rig_prior.max_sigmas of its prior from rest.
  bool runaway_params(const Eigen::VectorXd& theta) const {
    return (theta.size() && !(theta.cwiseAbs().maxCoeff() <= 20 * M_PI / 180)) ||
           prior.max_sigmas_from_rest(theta) > options.rig_prior.max_sigmas;
  }
  // The rig's step from the previous frame in units of the keyframe's mean scene depth (the
  // step is taken from the previous frame, not from the keyframe, so the bound on it does not
  // depend on how far the keyframe lies behind).
  double step_from_previous(const Eigen::Isometry3d& rigf_from_rigk) const {
    return (world_prev.inverse() * world_from_kf * rigf_from_rigk.inverse()).translation().norm() *
           mean_idepth;
  }
  // A diverged solution: not finite, a step from the previous frame longer than the mean scene
  // depth, or a runaway rig parameter. It is lost whatever its residual says.
  bool diverged(const TrackResult& t) const {
    return !finite_pose(t.rigf_from_rigk) || !t.theta.allFinite() ||
           !(step_from_previous(t.rigf_from_rigk) <= 1.0) || runaway_params(t.theta);
  }
  int64_t last_timestamp = 0;
  int keyframe_id = -1;
  int keyframe_count = 0;
};

Odometry::Odometry(vk::Context& ctx, const Rig& rig, const OdometryOptions& options,
                   OdometryObserver* observer) {
  rig.validate("rig");
  options.validate();
  RigModelOptions mo;
  mo.pan_lambda = options.pan_lambda;
  // Pair lists are checked against the rig here, so a bad one fails before any frame.
  const PairConfig mapping = odometry_mapping_pairs(options, rig.num_cameras());
  // Distorted cameras are undistorted to pinhole once per frame (maps computed here, once);
  // the pipeline only ever sees pinhole cameras. Stereo pairs are not rectified (docs/DESIGN.md).
  Rig pinhole = rig;
  std::vector<std::unique_ptr<Undistorter>> undistorters;
  std::vector<cv::Size> input_sizes;
  for (const auto& cam : rig.cameras) input_sizes.emplace_back(cam.width, cam.height);
  for (int c = 0; c < rig.num_cameras(); ++c) {
    if (rig.cameras[c].model == CameraModel::kPinhole) {
      undistorters.emplace_back(nullptr);
      continue;
    }
    undistorters.push_back(std::make_unique<Undistorter>(rig.cameras[c]));
    pinhole.cameras[c] = undistorters.back()->target();
  }
  // The processing resolution (image_scale): the pinhole cameras resampled once more, by area.
  if (options.image_scale != 1.0)
    for (auto& cam : pinhole.cameras) cam = scaled_pinhole(cam, options.image_scale);
  // Images beyond the device's limits fail here, before any allocation, for every embedding
  // program (flexvo run checks the given rig earlier, naming the dataset).
  check_rig_fits_device(ctx, pinhole, options.tracker, mapping, "rig");
  auto model = make_rig_model(resolve_rig_model(options.rig_model, rig.num_cameras()), pinhole, mo);
  impl_ = std::make_unique<Impl>(ctx, std::move(pinhole), options, std::move(model),
                                 std::move(undistorters), std::move(input_sizes), observer);
}

Odometry::~Odometry() = default;

PairConfig odometry_mapping_pairs(const OdometryOptions& options, int num_cameras) {
  const std::string spec = pairs_spec_of(options, num_cameras);
  parse_pairs(options.tracking_pairs.empty() ? spec : options.tracking_pairs, num_cameras,
              "tracking_pairs");
  return parse_pairs(options.mapping_pairs.empty() ? spec : options.mapping_pairs, num_cameras,
                     "mapping_pairs");
}

const RigModel& Odometry::rig_model() const { return *impl_->model; }
const Rig& Odometry::pinhole_rig() const { return impl_->rig; }
const OdometryOptions& Odometry::options() const { return impl_->options; }
int Odometry::keyframe_count() const { return impl_->keyframe_count; }

void Odometry::finish() {
  impl_->emit_keyframe();
  impl_->has_keyframe = false;
}

// One frame (docs/DESIGN.md, "Data flow of one frame"): prepare, then initialise the first
// keyframe or estimate the motion, decide what the map does and do it; then emit the result.
OdometryResult Odometry::track(const FrameBundle& bundle, const FrameOracle* oracle) {
  Impl& s = *impl_;
  const auto t_start = std::chrono::steady_clock::now();
  OdometryResult r;
  r.timestamp_ns = bundle.timestamp_ns;
  const std::vector<cv::Mat> images = s.prepare_frame(bundle, r);
  if (!s.initialised) {
    s.initialise(bundle, images, oracle, r);
  } else {
    const Impl::Motion m = s.estimate_motion(bundle, images, oracle, r);
    const Impl::MapStep step = s.decide_keyframe(m, r);
    s.update_map(bundle, images, step, m, oracle, r);
  }
  s.emit(bundle, t_start, r);
  return r;
}

void Odometry::Impl::emit(const FrameBundle& bundle, std::chrono::steady_clock::time_point t_start,
                          OdometryResult& r) {
  last_timestamp = bundle.timestamp_ns;
  r.counters["bytes_read_back"] += bytes_read;
  bytes_read = 0;
  r.keyframe_id = keyframe_id;
  r.total_ms = ms_since(t_start);
  if (observer) observer->on_frame(r);
}

std::vector<cv::Mat> Odometry::Impl::prepare_frame(const FrameBundle& bundle, OdometryResult& r) {
  if (initialised && bundle.timestamp_ns <= last_timestamp)
    throw Error("frame " + std::to_string(bundle.index) + ": timestamp " +
                std::to_string(bundle.timestamp_ns) + " ns is not after the previous frame's " +
                std::to_string(last_timestamp) + " ns (frames must arrive in time order)");
  const auto t0 = std::chrono::steady_clock::now();
  if (bundle.images.size() != undistorters.size())
    throw Error("frame " + std::to_string(bundle.index) + ": " +
                std::to_string(bundle.images.size()) + " image(s) for a rig of " +
                std::to_string(undistorters.size()) + " camera(s)");
  std::vector<cv::Mat> images = bundle.images;
  for (size_t c = 0; c < images.size(); ++c) {
    if (undistorters[c])
      images[c] = undistorters[c]->apply(images[c]);  // checks the size itself
    else if (options.image_scale != 1.0)
      // A wrong size must not be resampled away: checked against the camera as given.
      check_camera_image(images[c], c, input_sizes[c].width, input_sizes[c].height);
    if (options.image_scale != 1.0) {
      const auto& cam = rig.cameras[c];
      cv::Mat scaled;
      cv::resize(images[c], scaled, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_AREA);
      images[c] = scaled;
    }
  }
  // A map's first frame is a keyframe: every camera. Any other frame: the cameras tracking and
  // the updates read, the rest when it becomes a keyframe (update_map: GpuFrame::upload_rest).
  const bool some = initialised && !tracked_cams.empty();
  const size_t bytes = frame.upload_and_record(stream, images, some ? &tracked_cams : nullptr);
  stream.submit_and_wait();
  r.counters["bytes_uploaded"] += double(bytes);
  r.counters["submissions"] += 1;
  r.times.ms["upload"] = ms_since(t0);
  return images;
}

void Odometry::Impl::initialise(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                                const FrameOracle* oracle, OdometryResult& r) {
  const OracleFields given = oracle_fields(oracle);
  const Eigen::Isometry3d world_from_rig =
      given.pose ? *oracle->world_from_rig : Eigen::Isometry3d::Identity();
  const Eigen::VectorXd theta = given.theta  ? *oracle->rig_params
                                : given.depth ? model->rest_params()
                                              : calibrated_rest_params(r);
  const auto t0 = std::chrono::steady_clock::now();
  make_first_keyframe(theta, oracle);
  add_mapper_counters(r);  // the first static stereo
  start_keyframe(bundle, images, world_from_rig, theta, ++keyframe_id);
  r.times.ms["map"] = ms_since(t0);
  ++keyframe_count;
  initialised = true;
  world_prev = world_prev2 = world_from_rig;
  velocity_known = false;
  theta_prev = theta;
  prior.reset(theta);
  r.status = OdometryStatus::kInitialising;
  r.world_from_rig = world_from_rig;
  r.rig_params = theta;
  r.rig_params_sigma = prior.covariance().diagonal().cwiseSqrt();
  r.is_keyframe = true;
  r.valid_share = 1.0;
  keep_provisional(images, world_from_rig, Eigen::Isometry3d::Identity(), theta, oracle, r);
}

Odometry::Impl::Motion Odometry::Impl::estimate_motion(const FrameBundle& bundle,
                                                       const std::vector<cv::Mat>& images,
                                                       const FrameOracle* oracle,
                                                       OdometryResult& r) {
  const auto t0 = std::chrono::steady_clock::now();
  const OracleFields given = oracle_fields(oracle);
  const bool oracle_theta = given.theta;
  Motion m;
  const double dt = double(bundle.timestamp_ns - last_timestamp) * 1e-9;
  if (given.pose) {
    m.world_from_rig = *oracle->world_from_rig;
    m.theta = oracle_theta ? *oracle->rig_params : theta_prev;
    m.rigf_from_rigk = m.world_from_rig.inverse() * world_from_kf;
    r.valid_share = 1.0;
    r.status = OdometryStatus::kOk;
    r.rig_params_sigma = Eigen::VectorXd::Zero(m.theta.size());
  } else {
    const RigPrior frame_prior = prior.predict(dt);
    const RigPrior* use_prior = prior.enabled() ? &frame_prior : nullptr;
    const Eigen::Isometry3d guess = prediction();
    const std::vector<Eigen::Vector2d> brightness_before = tracker.brightness();
    // A diverged result counts as lost from the start, so that the further starts below are
    // tried before the frame re-initialises the map (paper-720p seed 15: frame 2, tracked
    // against a first keyframe whose pan is 0.56 deg off, ran to a step of 1.2 mean scene
    // depths from the constant-velocity guess; docs/decisions.md, "Wrong basins").
    auto track = [&](const Eigen::Isometry3d& start, int first_level) {
      TrackResult t = tracker.track(frame, start, theta_prev, use_prior, first_level);
      if (diverged(t)) t.status = TrackStatus::kLost;
      return t;
    };
    TrackResult tr = track(guess, -1);
    int tracks = 1;
    double points = tr.points_evaluated, submissions = tr.submissions, dispatches = tr.dispatches;
    auto account = [&](const TrackResult& t) {
      ++tracks;
      points += t.points_evaluated;
      submissions += t.submissions;
      dispatches += t.dispatches;
    };
    if (!velocity_known && tracker_levels() > 2) {
      // No velocity yet (the first frame of a map): zero motion is a guess of nothing, and a
      // rig that already moves at speed may lie outside the coarsest level's basin or in a wrong
      // one. The same guess from the next finer level as well; it replaces the first result
      // when its status is better or its residual lower by more than 1%: two descents into the
      // same basin end within rounding of each other (KITTI 06 frame 1: 9.762 both), and
      // keeping the first then leaves a sequence that needs no second start as it was
      // (docs/decisions.md, "Wrong basins").
      TrackResult alt = track(guess, tracker_levels() - 2);
      account(alt);
      if (clearly_better(alt, tr)) tr = std::move(alt);
    }
    // A start from matched corners (vo/feature_start.h): wherever the rig moved, from the
    // retry level, once per frame at most. Tried for a frame without velocity, whose direct
    // result it replaces only when clearly better, and for one that every direct start below
    // leaves doubtful, where it competes as the hypotheses do (docs/decisions.md, "Feature
    // start").
    bool feature_tried = false;
    std::optional<Eigen::Isometry3d> feature;  // the corners' PnP, once tried
    auto feature_track = [&]() -> std::optional<TrackResult> {
      if (feature_tried) return {};
      feature_tried = true;
      feature = feature_guess(images[0]);
      r.counters["track_feature_start"] = feature ? 1 : 0;
      if (!feature) return {};
      TrackResult alt = track(*feature, options.retry_level);
      account(alt);
      return alt;
    };
    if (!velocity_known)
      if (auto alt = feature_track(); alt) {
        // The corners' PnP sees the rotation independently of the direct basins. A direct result
        // turned away from it by more than kFeatureAgreeDeg, where the feature start's own
        // result stays within it, is another basin, whatever its residual: the first keyframe's
        // depth may carry a pan error that no motion explains well (held-out street-drive seed
        // 11 at 12 m/s, bent by 0.64 deg of pan at frame 0: frame 1 tracked from zero motion to
        // 19.5 deg of rotation and 5.8 m backwards at a residual of 9.82, the feature start to
        // 0.8 deg at 10.04; the truth 0.1 deg and 1.2 m forwards; docs/decisions.md, "Held-out
        // street drives").
        const double direct_off = rotation_deg(tr.rigf_from_rigk, *feature);
        const double feature_off = rotation_deg(alt->rigf_from_rigk, *feature);
        const bool other_basin = direct_off > kFeatureAgreeDeg &&
                                 feature_off <= kFeatureAgreeDeg && alt->status == tr.status;
        if (other_basin) r.counters["track_feature_kept"] = 1;
        if (other_basin || clearly_better(*alt, tr)) tr = std::move(*alt);
      }
    const double ref_rms = reference_rms();
    // The residual above `ratio` times the recent frames' median (never without them).
    auto above = [&](double ratio, const TrackResult& t) {
      return ratio > 0 && std::isfinite(ref_rms) && t.residual_rms > ratio * ref_rms;
    };
    auto suspect = [&](const TrackResult& t) { return above(options.suspect_rms_ratio, t); };
    // A result whose residual has grown past keyframe.rms_ratio (but not to suspect_rms_ratio)
    // would become the next keyframe: a wrong basin there is baked into the map (real KITTI 03,
    // another float order: frames 69-71 turned 6-11 deg wrong at residual 19.7-20 against a
    // median of about 13.5, each a keyframe; docs/decisions.md, "Wrong basins"). Such a frame
    // gets the same alternatives as a suspect one, but keeps its own result unless one is
    // clearly better (a better status, or a residual more than 1% lower).
    auto stale = [&](const TrackResult& t) { return above(options.keyframe.rms_ratio, t); };
    const bool stale_only = tr.status == TrackStatus::kOk && !suspect(tr) && stale(tr);
    auto keep = [&](TrackResult& alt) {
      if (stale_only ? clearly_better(alt, tr) : better(alt, tr)) tr = std::move(alt);
    };
    // A result far from the constant-velocity prediction (kMaxStepChange of the mean scene
    // depth) gets the alternatives as well, where the frames before it give the map no residual
    // reference yet as everywhere else: a map's second frame cannot be suspect (held-out
    // street-drive seed 11 at 12 m/s, frame 2: 6.5 m from a predicted 2.4 m step at residual
    // 10.8, against 4.8 at frame 1, made a keyframe). It keeps its own result unless one is
    // better. Not while a pan settling is ahead: the prediction then comes from frames tracked
    // against depth whose scale the settling will change (paper-720p seed 20, bent by 0.59 deg:
    // its frame 2 retried into a lower residual, the keyframe and the settling came three frames
    // later and settled -0.52 deg; docs/decisions.md, "Held-out street drives").
    const bool judge_far = !settling_ahead(oracle);
    // While a settling is ahead, a result far from the prediction is doubtful where it explains
    // the frame worse than the prediction it was tracked from (the mean robust energy at the
    // finest level, the result's its residual squared): descending from the coarse levels took
    // it out of the start's own basin into a worse one. A rig bent by 0.57 deg of pan that
    // stands still for its first frames (held-out paper-720p seed 11): frame 2, a noisy copy of
    // the keyframe, tracked from zero motion to 0.12 mean scene depths and 7 deg at residual
    // 11.0, zero motion explaining it at 2.7, as frame 1 (docs/decisions.md, "Standing still").
    // The prediction is evaluated with the brightness from before the frame: with the result's
    // own it scored 123.7 against the result's 121.9.
    std::optional<double> e_start;  // the prediction's energy at the finest level, once asked
    auto worse_than_start = [&](const TrackResult& t) {
      if (!e_start) {
        TrackResult work;
        const auto bres = tracker.brightness();
        tracker.set_brightness(brightness_before);
        e_start = tracker.energy_at(options.tracker.finest_level, guess, theta_prev, &work);
        tracker.set_brightness(bres);
        points += work.points_evaluated;
        submissions += work.submissions;
        dispatches += work.dispatches;
      }
      return !(t.residual_rms * t.residual_rms <= *e_start);
    };
    auto doubtful = [&](const TrackResult& t) {
      return t.status != TrackStatus::kOk || suspect(t) || (stale_only && stale(t)) ||
             (far_from_prediction(t.rigf_from_rigk) && (judge_far || worse_than_start(t)));
    };
    if (doubtful(tr) && can_retry()) {
      // The guess is usually close (constant velocity); what goes wrong is the coarsest
      // levels pulling it into another basin. The same guess again from a finer level:
      TrackResult alt = track(guess, options.retry_level);
      account(alt);
      keep(alt);
    }
    if (doubtful(tr) && options.max_hypotheses > 0) {
      // A weak, lost or suspect result from the constant-velocity guess may be a wrong basin (a
      // turn that starts from rest, a sudden stop, a double step on a repetitive facade): score
      // other starting points on a coarse level, track the best in full and keep the best
      // result (DSO's recovery idea).
      TrackResult scoring;
      const auto starts = best_hypotheses(guess, theta_prev, options.max_hypotheses,
                                          options.hypothesis_angle_deg, scoring);
      points += scoring.points_evaluated;
      submissions += scoring.submissions;
      dispatches += scoring.dispatches;
      for (const auto& start : starts) {
        TrackResult alt = track(start, -1);
        account(alt);
        keep(alt);
        if (!doubtful(tr)) break;
      }
    }
    if (doubtful(tr))
      if (auto alt = feature_track()) keep(*alt);
    // The next frame starts from the kept result's brightness, not from the last one tried.
    if (tracks > 1) {
      const bool kept = tr.status != TrackStatus::kLost &&
                        tr.brightness.size() == brightness_before.size();
      tracker.set_brightness(kept ? tr.brightness : brightness_before);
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
    // Every result tried went through track(), so a diverged one is kLost already; the oracle's
    // theta, where given, is checked as well. A runaway rig parameter restarts from rest.
    m.runaway = runaway_params(m.theta);
    m.lost = tr.status == TrackStatus::kLost || !m.theta.allFinite() || m.runaway;
    m.suspect = suspect(tr);
    m.stale = stale(tr);
    r.status = tr.status == TrackStatus::kWeak || m.suspect ? OdometryStatus::kWeak
                                                             : OdometryStatus::kOk;
    r.counters["track_suspect"] = m.suspect ? 1 : 0;
    // A suspect result is rejected for the prediction only where the prediction explains the
    // frame at least as well (the energy of each at the finest level: the result's is its
    // residual_rms squared, the prediction's one evaluation). A rig that stood still
    // and drives off (real KITTI 06 with eight frames of a stop put in) has a reference of
    // noise-level residuals, every correct step after the stop is far above it, and keeping the
    // zero-motion prediction for each left the rig standing while the car drove on (ATE 0.061 ->
    // 1.44 m); there the prediction, metres off, explains the frame far worse than the result.
    // Such a result is kept (still reported weak: it neither refines depth nor becomes a
    // keyframe) and the reference starts again from its residual: the recent frames' residuals
    // no longer describe what a tracked frame looks like (docs/decisions.md, "Standing still").
    bool keep_suspect = false;
    if (!m.lost && m.suspect) {
      TrackResult work;
      const double e_guess =
          tracker.energy_at(options.tracker.finest_level, guess, theta_prev, &work);
      r.counters["track_points_evaluated"] += work.points_evaluated;
      r.counters["submissions"] += work.submissions;
      r.counters["dispatches"] += work.dispatches;
      keep_suspect = tr.residual_rms * tr.residual_rms < e_guess;
    }
    if (keep_suspect) recent_rms.clear();
    if (!m.lost) remember_rms(tr.residual_rms);
    r.counters["track_suspect_kept"] = keep_suspect ? 1 : 0;
    if (m.lost) {
      // Never return a NaN pose: continue from the constant-velocity prediction.
      m.rigf_from_rigk = guess;
      m.theta = theta_prev;
      prior.reset(m.theta);
    } else if (m.suspect && !keep_suspect) {
      // No start found a residual near the recent frames' and the prediction explains the frame
      // as well: the measurement is rejected (as a filter gates an outlier) and the frame keeps
      // the constant-velocity prediction, so that neither its pose nor the next frame's guess
      // carries a wrong basin.
      m.rigf_from_rigk = guess;
      m.theta = theta_prev;
    } else if (!oracle_theta) {
      prior.update(m.theta, tr.theta_covariance);
    }
    r.rig_params_sigma = prior.covariance().diagonal().cwiseSqrt();
    m.world_from_rig = normalized(world_from_kf * m.rigf_from_rigk.inverse());
  }
  r.times.ms["track"] = ms_since(t0);
  ++frames_since_kf;
  return m;
}

bool Odometry::Impl::settle_initial_pan(Motion& m, OdometryResult& r) {
  pan_settled = true;
  keyframes_since_pan = 0;
  // The second look (initial_pan_second_distance) refines the first settling's pan on the fine
  // grid; a first settling of a map's first keyframe leaves it ahead.
  const bool second_look = first_of_map && pan_looks == 1;
  const bool look_again = first_of_map && pan_looks == 0 &&
                          options.initial_pan_second_distance > 0 && tracks_across_cameras();
  pan_looks = first_of_map ? pan_looks + 1 : 0;
  // Candidate pans move theta along the model's pan direction (stereo3: its pan; free_rotation
  // with two cameras: camera 1's rotation that toes it in).
  const Eigen::VectorXd pan_dir = model->pan_direction();
  if (pan_dir.size() == 0 || options.initial_pan_range_deg <= 0 ||
      mapper.pairs().static_pairs.empty())
    return false;
  // The first keyframe's frame again (its images are kept for the observer); only this step
  // needs it, so it lives here.
  GpuFrame key(ctx, ops, rig, frame.num_levels());
  r.counters["bytes_uploaded"] += double(key.upload_and_record(stream, pending.images));
  stream.submit_and_wait();
  r.counters["submissions"] += 1;
  const Eigen::VectorXd theta_kf0 = theta_kf;
  // Where each candidate's tracking starts: the frame's motion, and its theta relative to the
  // keyframe's (kept while the keyframe's pan moves). That result was tracked against depth at
  // the wrong pan and can be a basin of that depth's distortion: paper-720p seed 11 (bent at
  // frame 0 by 0.57 deg of pan, 0.52 of roll, 0.53 of tilt) tracked its settling frame 3 m from
  // a predicted step of 0.34 m (0.4 of the mean scene depth) with 1.9 deg of roll, and the
  // candidates started from there (some then 250-760 m away at a residual RMS of 0.9: the scene
  // collapsed onto a few pixels) settled pan 0.4 deg off. A result far from the constant-velocity
  // prediction (far_from_prediction) is not a start: the prediction, with the previous frame's
  // theta, is. A candidate far from the prediction scores as lost; far as a rescaled motion
  // (far_apart_rescaled: along the prediction not within 1/3 to 3 times its length, or across it
  // beyond kMaxStepChange plus its length), since the prediction comes from frames tracked
  // against the old pan's depth, whose scale each candidate pan changes. With kMaxStepChange
  // alone, held-out flex-3deg seed 2 (bent by -2.08 deg of pan at frame 0, predicted 0.15 mean
  // depths from the keyframe) had every candidate from -1.0 deg on, the true pan's included,
  // 0.10-0.12 mean depths from the prediction, and its settling stopped at -1.0; seed 3's
  // candidate 2.75 deg off lies 2.14 times the prediction's length along it and 0.14 mean depths
  // across. paper-720p seed 20's candidates, which ran backwards (-1.7 to -17 times the
  // prediction), stay lost (docs/decisions.md, "Initial pan").
  const bool from_prediction = far_from_prediction(m.rigf_from_rigk);
  const Eigen::Isometry3d start_pose =
      from_prediction ? prediction() : m.rigf_from_rigk;
  // theta of the frame relative to the keyframe's is kept while the keyframe's pan moves.
  const Eigen::VectorXd dtheta = (from_prediction ? theta_prev : m.theta) - theta_kf0;
  // A candidate pan with the other parameters the keyframe's static pairs give at that pan.
  // The calibration holds pan at rest (static stereo cannot see it), and what it fits for the
  // others depends on that pan: a pan error tilts the epipolar lines by about pan * x * y / f
  // pixels, which a roll takes up where the matches are not symmetric in y (paper-720p seed 7:
  // true pan -0.49 deg, roll calibrated 0.380 at rest pan and 0.327 at the true pan, true
  // 0.328). So each candidate refits them to the keyframe's matches with its pan held: the
  // candidate at the current pan gets the calibration itself (the same fit). Without matches
  // of this keyframe (a later settling, or calibrate_first_frame off) only pan moves.
  const bool refit = calib_keyframe_id == pending.id && !calib_matches.empty();
  auto with_pan = [&](double pan_offset) {
    Eigen::VectorXd th = theta_kf0 + pan_offset * pan_dir;
    if (!refit) return th;
    // Rest, with th's pan.
    const Eigen::VectorXd rest = model->rest_params();
    const Eigen::VectorXd start = rest + (pan_dir.dot(th - rest) / pan_dir.squaredNorm()) * pan_dir;
    return fit_static_params(calib_matches, *model, focal_lengths(), start);
  };
  // Every candidate's static stereo with the keyframe's static brightness (the first static
  // stereo's), so that their errors are compared under one brightness.
  auto static_stereo = [&](const Eigen::VectorXd& th) {
    mapper.initialise(key, cam_from_rig(th), /*probe_brightness=*/false);
    add_mapper_counters(r);
    return mapper_depth();
  };
  // Tracked without the depth-variance weighting: the candidates are compared by their
  // photometric error, and each candidate's own variances would weigh each differently (with
  // them, paper-720p seed 10 settled its pan 0.05 deg off instead of 0.01).
  auto account = [&](const TrackResult& t, double extra_submissions = 0) {
    r.counters["track_points_evaluated"] += t.points_evaluated;
    r.counters["submissions"] += t.submissions + extra_submissions;
    r.counters["dispatches"] += t.dispatches;
  };
  // A second look starts from a motion tracked against the settled depth, close to each
  // candidate's: its candidates start at retry_level, below the coarsest levels whose wide
  // basins pulled a close start away (paper-720p seed 7, 2 m from the keyframe: the candidate
  // at the current pan tracked from the coarsest level to 3.6 m, residual 11.7 against 6.2).
  const int start_level = second_look && can_retry() ? options.retry_level : -1;
  // The keyframe's images are set with a dozen depths: their part of the point selection once.
  KeyframeImageCache key_images;
  // A candidate tracked from the coarsest level that ends turned more than kMaxTurnChangeDeg from
  // a start that came from tracked frames (a velocity) was pulled into another basin there: it is
  // tracked again from retry_level, and the better of the two kept. A rig bent by +0.59 deg of
  // pan that stood still for its first ten frames (held-out paper-720p seed 20) settled four
  // frames after driving off: every candidate, started 0.05 deg from the prediction, ended 5-15
  // deg from it at residuals of 10.4-11.4 and the wrong side won (-0.53 deg); from retry_level
  // the errors fall to 3.8 at +0.5 deg (docs/decisions.md, "Standing still").
  auto track_with = [&](const Eigen::VectorXd& th, const DepthMaps& depth,
                        const RigPrior* frame_prior = nullptr, int end_level = -1) {
    tracker.set_keyframe(key, depth.idepth, th, {}, &key_images);
    TrackResult tr =
        tracker.track(frame, start_pose, th + dtheta, frame_prior, start_level, end_level);
    r.counters["initial_pan_candidates"] += 1;
    account(tr);
    if (start_level < 0 && velocity_known && can_retry() && options.retry_level > end_level &&
        !(rotation_deg(tr.rigf_from_rigk, start_pose) <= kMaxTurnChangeDeg)) {
      TrackResult alt = tracker.track(frame, start_pose, th + dtheta, frame_prior,
                                      options.retry_level, end_level);
      r.counters["initial_pan_retried"] += 1;
      account(alt);
      if (better(alt, tr)) tr = std::move(alt);
    }
    return tr;
  };
  auto score = [&](const TrackResult& tr) {
    return tr.status == TrackStatus::kLost ||
                   (velocity_known &&
                    far_apart_rescaled(tr.rigf_from_rigk, prediction(), 1.0 / 3, 3.0, 1.0))
               ? INFINITY
               : tr.residual_rms;
  };
  // Static stereo once at the current pan; a pan change only rotates each camera about its
  // centre, so the matched pixel pairs stay and the coarse candidates re-triangulate them
  // (exact for the match, on the host, far cheaper than a search per candidate).
  // (The same search at the same rig parameters on the same images gives the same depth bit for
  // bit: the keyframe's first static stereo is used instead where it was kept.)
  const DepthMaps depth0 = !first_static.idepth.empty() ? first_static : static_stereo(theta_kf0);
  first_static = {};
  // A candidate's score and its valid share (the wide scan below compares shares).
  struct Scored {
    double e = NAN, share = NAN;
  };
  auto scored = [&](const TrackResult& t) { return Scored{score(t), t.valid_share}; };
  // The candidate at the current pan is depth0 itself, searched and tracked once for both grids.
  Scored current;
  auto at_current_pan = [&]() {
    if (std::isnan(current.e)) current = scored(track_with(theta_kf0, depth0));
    return current.e;
  };
  // Coarse grid: re-triangulated depth. Fine grid (a fifth of the step, +-1 point around the
  // coarse best, walked on while its minimum is at an end): static stereo searched again, which
  // the re-triangulation only approximates (regularisation and range clipping are not
  // pan-invariant). Then a parabola through the minimum and its neighbours. Where the error is
  // unimodal over the points walked this ends at the same three points as a +-2 grid would,
  // with one or two static stereo runs fewer.
  // The coarse grid only brackets the fine one, so its candidates are tracked down to level 1:
  // at level 0 a candidate 0.25 deg or more off converges slowly (up to the iteration cap) to
  // an error that ranks the same.
  const int coarse_end = std::min(1, tracker_levels() - 1);
  const bool coarse_is_full = tracker.options().finest_level >= coarse_end;
  // Each coarse pan tracked once.
  std::map<double, Scored> coarse_at;
  auto coarse = [&](double pan_offset) {
    if (const auto it = coarse_at.find(pan_offset); it != coarse_at.end()) return it->second.e;
    if (pan_offset == 0.0 && coarse_is_full) {
      at_current_pan();
      return (coarse_at[0.0] = current).e;
    }
    const Eigen::VectorXd th = pan_offset == 0.0 ? theta_kf0 : with_pan(pan_offset);
    const TrackResult t = track_with(
        th, pan_offset == 0.0 ? depth0 : DepthMaps{retriangulate(depth0.idepth, theta_kf0, th), {}},
        nullptr, coarse_end);
    return (coarse_at[pan_offset] = scored(t)).e;
  };
  // Each pan searched once: a fine walk re-centred on a point of the coarse-step walk below
  // starts at that point.
  std::map<double, double> searched_at;
  auto searched = [&](double pan_offset) {
    if (pan_offset == 0.0) return at_current_pan();
    if (const auto it = searched_at.find(pan_offset); it != searched_at.end()) return it->second;
    const Eigen::VectorXd th = with_pan(pan_offset);
    return searched_at[pan_offset] = score(track_with(th, static_stereo(th)));
  };
  // Extends a grid (offsets o, errors e) at the end that holds its minimum while that minimum
  // is finite and next(front) gives an offset (NAN: none); returns the minimum's index.
  auto walk = [](std::vector<double>& o, std::vector<double>& e, auto&& next, auto&& error) {
    int m = int(std::min_element(e.begin(), e.end()) - e.begin());
    while ((m == 0 || m + 1 == int(e.size())) && std::isfinite(e[m])) {
      const bool front = m == 0;
      const double x = next(front);
      if (std::isnan(x)) break;
      o.insert(front ? o.begin() : o.end(), x);
      const double ex = error(x);
      e.insert(front ? e.begin() : e.end(), ex);
      m = int(std::min_element(e.begin(), e.end()) - e.begin());
    }
    return m;
  };
  const double step = options.initial_pan_step_deg * M_PI / 180.0;
  const int n = std::max(
      1, int(std::floor(options.initial_pan_range_deg / options.initial_pan_step_deg + 1e-9)));
  // A second look has no coarse grid: its fine grid is about the current pan.
  std::vector<double> offsets{0.0}, energy{0.0};
  // How far any walk may go: within the runaway guard's bound on the rig parameters.
  auto within_guard = [&](double pan_offset) {
    return !runaway_params(theta_kf0 + pan_offset * pan_dir);
  };
  // The coarse grid's next point a step beyond its front or back end (NAN: beyond the guard).
  auto coarse_next = [&](bool front) -> double {
    const double o = front ? offsets.front() - step : offsets.back() + step;
    return within_guard(o) ? o : NAN;
  };
  int b = 0;
  if (!second_look) {
    offsets.clear();
    energy.clear();
    for (int i = -n; i <= n; ++i) {
      offsets.push_back(i * step);
      energy.push_back(coarse(i * step));
    }
    // A minimum at an end of the coarse grid: walk on that way, as far as the runaway guard's
    // bound (a rig bent beyond initial_pan_range_deg at the first frame; the fine walk below
    // may then go as far as the coarse one did).
    b = walk(offsets, energy, coarse_next, coarse);
    // The wide scan: beyond the coarse grid as walked, every second coarse step out to
    // +-initial_pan_wide_deg. Over +-1 deg about a rig bent by 2 deg the error can be flat within
    // its noise, lowest on the wrong side (held-out flex-3deg seed 2 at its 512x512: 8.06-8.35,
    // lowest at +0.5 deg against a true -2.08), while farther out it is lowest near the truth
    // (6.64 at -2.0). A wide candidate counts only where it keeps initial_pan_wide_share of the
    // valid share of the candidate at the current pan (on real KITTI 06, L2L, the error at large
    // offsets is rugged: -2.5 deg gave 10.26 against 10.84 at rest at a valid share of 0.61
    // against 0.79; the synthetic rigs' candidates keep 0.96-1.0 of it), and only where static
    // stereo searched at its pan tracks with a lower error than searched at the grid's minimum:
    // the re-triangulated depth only approximates it, the less the farther from the old pan (real
    // KITTI 06 every 4th frame: -3.0 deg had a coarse error of 11.6 against 13.0 at rest and a
    // valid share of 0.71 against 0.56, and its searched depth tracked at 18.0). A confirmed wide
    // candidate becomes the centre of a coarse walk of its own.
    const double wide = options.initial_pan_wide_deg * M_PI / 180.0;
    if (wide > 0) {
      // (The grid holds the current pan: i = 0.)
      const double min_share = options.initial_pan_wide_share * coarse_at.at(0.0).share;
      double best_e = energy[b], best_o = NAN;
      for (const double side : {-1.0, 1.0}) {
        for (double o = (side < 0 ? offsets.front() : offsets.back()) + side * 2 * step;
             std::abs(o) <= wide + 1e-9 && within_guard(o); o += side * 2 * step) {
          const double e = coarse(o);
          if (coarse_at.at(o).share >= min_share && e < best_e) {
            best_e = e;
            best_o = o;
          }
        }
      }
      if (!std::isnan(best_o) && searched(best_o) < searched(offsets[b])) {
        offsets = {best_o - step, best_o, best_o + step};
        energy = {coarse(offsets[0]), best_e, coarse(offsets[2])};
        b = walk(offsets, energy, coarse_next, coarse);
      }
    }
  }
  const double fine = step / 5;
  // Fine point i: the centre plus i fine steps, beyond +-2 one step from its neighbour (the
  // same values as the +-2 grid this replaced, extended step by step).
  double centre = offsets[b];
  auto fine_offset = [&](int i) {
    double o = centre + std::clamp(i, -2, 2) * fine;
    for (int k = 2; k < std::abs(i); ++k) o += i < 0 ? -fine : fine;
    return o;
  };
  // A minimum at an end of the fine grid: extend the grid that way, as far as the search range.
  // (It was 5 points at most: held-out paper-720p seed 20, true pan +0.59 deg at frame 0, got a
  // coarse minimum at 0 where every other coarse candidate's motion was implausible, and its
  // fine walk was still descending when the bound stopped it at +0.30 deg.)
  double range = std::max(options.initial_pan_range_deg * M_PI / 180.0,
                          std::max(-offsets.front(), offsets.back())) +
                 1e-9;
  auto in_range = [&](int i) { return std::abs(fine_offset(i)) <= range; };
  std::vector<double> fo, fe;
  for (;;) {
    fo.clear();
    fe.clear();
    for (int i = -1; i <= 1; ++i) {
      fo.push_back(fine_offset(i));
      fe.push_back(searched(fo.back()));
    }
    int lo = -1, hi = 1;  // the fine points walked
    b = walk(fo, fe, [&](bool front) -> double {
      const int i = front ? lo - 1 : hi + 1;
      if (!in_range(i)) return NAN;
      (front ? lo : hi) = i;
      return fine_offset(i);
    }, searched);
    // Stopped by the range while still descending: the coarse candidates' re-triangulated depth,
    // from matches at the old pan, can miss a minimum far from it (held-out flex-3deg seed 5,
    // bent by -2.90 deg of pan, -2.42 of roll and 2.36 of tilt at frame 0: a coarse minimum at
    // -1.25 deg, 2.5% above the one at -2.75, while the searched depth's error fell from 7.34 to
    // 7.00 between -1.3 and -1.5). Walk on that way on the coarse step with static stereo
    // searched, while the error falls, as far as the runaway guard; then a fine walk about the
    // last point. A walk that ends inside the range, as every other one, is not touched.
    if (!((b == 0 || b + 1 == int(fe.size())) && std::isfinite(fe[b]))) break;
    const double dir = b == 0 ? -1.0 : 1.0;
    double at = fo[b], e_at = fe[b], last = at;
    while (within_guard(last + dir * step)) {
      last += dir * step;
      const double e = searched(last);
      if (!(e < e_at)) break;
      at = last;
      e_at = e;
    }
    if (at == fo[b]) break;  // no lower error a coarse step on
    centre = at;
    range = std::max(range, std::abs(at) + step + 1e-9);
  }
  double best = fo[b];
  if (b > 0 && b + 1 < int(fe.size()) && std::isfinite(fe[b - 1]) && std::isfinite(fe[b + 1])) {
    const double den = fe[b - 1] - 2 * fe[b] + fe[b + 1];
    if (den > 0) best += std::clamp(0.5 * (fe[b - 1] - fe[b + 1]) / den, -0.5, 0.5) * fine;
  }
  if (!std::isfinite(fe[b])) best = 0.0;  // nothing tracked: keep the calibration's pan
  const Eigen::VectorXd th = with_pan(best);
  const DepthMaps depth = static_stereo(th);
  // The frame's result is tracked with its prior (this frame's posterior, moved with the
  // keyframe's pan), as every other frame is. Without it, a rig parameter that no tracked pair
  // sees apart from the rig's own rotation (with L2L, every parameter: a camera's rotation about
  // its centre is the rig's) is left to rounding: on real KITTI 03 from frame 60, every second
  // frame, pan came out at -0.35 deg on a rigid rig and its rotation went into the motion
  // (docs/decisions.md, "Initial pan").
  RigPrior settled_prior;
  const RigPrior* use_prior = nullptr;
  if (prior.enabled()) {
    settled_prior = prior.predict(0.0);
    settled_prior.mean = th + dtheta;
    use_prior = &settled_prior;
  }
  // The frames tracked against this keyframe at its old pan (provisional) are tracked again
  // against the settled depth, each from its own motion and theta moved with the keyframe's pan,
  // with a prior as this frame's: their poses carried the old pan's depth scale (paper-720p seed
  // 13, pan 0.60 deg off at frame 0: steps of 0.27-0.30 m for 0.17, 0.35 m off by frame 3, then
  // 0.007 m from the settling frame on). Before this frame's own tracking, whose set_keyframe
  // resets the brightness, so the run after them is the same bit for bit; a re-tracking that is
  // lost or lands far from the frame's first result keeps that result. Far as a rescaled motion
  // (far_apart_rescaled: along the first result not within 1/3 to 3 times its length, or beyond
  // kMaxStepChange across it): the settled pan rescales the depth, and each frame's motion with
  // it, the more the farther it lies (held-out flex-3deg seed 2, settled 2.0 deg from rest: the
  // re-tracked frames 1-5 moved by 0.018-0.105 mean depths, and with kMaxStepChange alone
  // frame 5 kept its old-pan result at a pan error of 2.3 deg; seeds 3 and 5, settled 2.8-3.0
  // deg from rest, rescaled by more than 2). Across it stays kMaxStepChange: paper-720p seed
  // 20's second look (0.04 deg) re-tracked frame 9 1 m sideways of its first result.
  if (!provisional_frames.empty()) {
    GpuFrame other(ctx, ops, rig, frame.num_levels());
    tracker.set_keyframe(key, depth.idepth, th, {}, &key_images);
    for (auto& p : provisional_frames) {
      if (p.keyframe) {
        p.reported.rig_params = th;
        p.reported.changed = true;
        continue;
      }
      r.counters["bytes_uploaded"] += double(other.upload_and_record(stream, p.images));
      stream.submit_and_wait();
      const Eigen::VectorXd start = th + (p.reported.rig_params - theta_kf0);
      RigPrior kept_prior;
      if (use_prior) {
        kept_prior = *use_prior;
        kept_prior.mean = start;
      }
      auto retrack = [&](int first_level, double extra_submissions) {
        const TrackResult t = tracker.track(other, p.rigf_from_rigk, start,
                                            use_prior ? &kept_prior : nullptr, first_level);
        r.counters["initial_pan_retracked"] += 1;
        account(t, extra_submissions);
        return t;
      };
      // A re-tracking whose residual is suspect against the frame's result keeps that result:
      // held-out paper-720p seed 34's second look re-tracked frame 6 from its settled pose (0.003
      // m off, residual 4.69) into another basin 0.62 m off at residual 10.7, within the rescaled
      // bounds, while frames 5 and 7 re-tracked at 4.5 and 5.0 (ATE 0.336% of path). So does one
      // turned more than kMaxTurnChangeDeg from it (a pan change rescales the depth; it does not
      // turn the frame).
      auto refused = [&](const TrackResult& t) {
        return t.status == TrackStatus::kLost || !finite_pose(t.rigf_from_rigk) ||
               !t.theta.allFinite() ||
               far_apart_rescaled(t.rigf_from_rigk, p.rigf_from_rigk, 1.0 / 3, 3.0, 0.0) ||
               suspect_against(t.residual_rms, p.residual_rms) ||
               !(rotation_deg(t.rigf_from_rigk, p.rigf_from_rigk) <= kMaxTurnChangeDeg);
      };
      TrackResult t = retrack(-1, 1);  // (1: the upload's submission)
      // A refused re-tracking from the coarsest level is tried once more from retry_level, as
      // the candidates are (held-out paper-720p seed 20, settled at frame 5 after a first
      // keyframe 0.59 deg off: frames 1-4, tracked 1.6 times too far against the old pan's depth,
      // re-tracked from the coarsest level to 1.6-10.7 m and 4-27 deg off at residuals of 10-11,
      // and kept their old-pan results, 0.6 deg of pan off).
      if (refused(t) && can_retry()) t = retrack(options.retry_level, 0);
      if (refused(t)) continue;
      p.residual_rms = t.residual_rms;
      p.reported.world_from_rig = normalized(world_from_kf * t.rigf_from_rigk.inverse());
      p.reported.rig_params = t.theta;
      p.reported.changed = true;
      p.rigf_from_rigk = t.rigf_from_rigk;
      // Its update of the keyframe was made at the old pan, into the depth the settling
      // replaced: it updates the settled depth again, as tracked now, as it would have (a frame
      // that is not ok would not have updated it). Oldest first, as they came; the settling
      // frame's own update follows in update_map.
      if (t.status == TrackStatus::kOk) {
        mapper.update(other, t.rigf_from_rigk, cam_from_rig(t.theta));
        add_mapper_counters(r);
      }
    }
  }
  if (look_again)
    pan_settled = false;  // they stay provisional for the second look
  else
    confirm_provisional(r);
  TrackResult tr = track_with(th, depth, use_prior);
  // From the coarsest level that tracking can fall into another basin of the settled depth where
  // the candidates, tracked without the prior, did not: held-out paper-720p seed 20 settled pan
  // at +0.554 deg (true +0.590), and its settling frame then tracked 1.8 m from the predicted
  // 0.34 m step at residual 11.0 (the best candidate's 3.9), a keyframe whose error stayed in
  // every later pose (ATE 1.49% of path, drift 14%). A result that is not ok, lies far from the
  // prediction, or whose residual is suspect against the best candidate's is tracked again from
  // the same start at retry_level, and the better kept (seed 20: 0.345 m, residual 3.95).
  auto doubtful = [&](const TrackResult& t) {
    return t.status != TrackStatus::kOk || far_from_prediction(t.rigf_from_rigk) ||
           suspect_against(t.residual_rms, fe[b]);
  };
  if (doubtful(tr) && can_retry()) {
    TrackResult alt = tracker.track(frame, start_pose, th + dtheta, use_prior, options.retry_level);
    r.counters["track_hypotheses"] += 1;
    account(alt);
    if (better(alt, tr)) tr = std::move(alt);
  }
  theta_kf = th;
  pending.rig_params = th;
  pending.cam_from_rig = cam_from_rig(th);
  mean_idepth = mean_inverse_depth(depth.idepth);
  set_feature_keyframe(depth.idepth[0]);
  m.rigf_from_rigk = tr.rigf_from_rigk;
  m.theta = tr.theta;
  m.world_from_rig = normalized(world_from_kf * m.rigf_from_rigk.inverse());
  prior.reset(m.theta);
  r.residual_rms = tr.residual_rms;
  r.valid_share = tr.valid_share;
  r.counters[second_look ? "initial_pan_second_deg" : "initial_pan_deg"] = best * 180.0 / M_PI;
  r.counters["initial_pan_from_prediction"] = from_prediction ? 1 : 0;
  return true;
}

bool Odometry::Impl::turn_overlap_or_age(const Motion& m, const OdometryResult& r) const {
  const KeyframeOptions& ko = options.keyframe;
  const double angle = Eigen::AngleAxisd(m.rigf_from_rigk.rotation()).angle() * 180.0 / M_PI;
  return angle > ko.angle_deg || r.valid_share < ko.min_valid_share ||
         frames_since_kf >= ko.max_frames;
}

bool Odometry::Impl::keep_for_second_look(const Motion& m, const OdometryResult& r) const {
  // (m.stale is not asked: it was the residual against the old pan's depth, which the
  // settling replaced; r's residual and valid share are the settled frame's.)
  if (turn_overlap_or_age(m, r)) return false;
  // The next frame, a step as long as this one's further on, stays within far_distance.
  const double dist = m.rigf_from_rigk.translation().norm() * mean_idepth;
  return dist + step_from_previous(m.rigf_from_rigk) <= options.keyframe.far_distance;
}

Odometry::Impl::MapStep Odometry::Impl::decide_keyframe(const Motion& m,
                                                        const OdometryResult& r) const {
  // Lost: re-initialise from static stereo (or random depth) at the current frame.
  if (m.lost) return MapStep::kReinitialise;
  // A frame weak by its residual neither refines depth nor becomes a keyframe: its pose may be
  // a wrong basin, and depth triangulated from it would bake the error into the map. (A frame
  // weak only by its valid share has a sound pose and little overlap left: it goes on to the
  // keyframe decision, whose min_valid_share makes it the next keyframe.)
  if (m.suspect || (r.status == OdometryStatus::kWeak && r.residual_rms > options.tracker.ok_rms))
    return MapStep::kNone;
  const Eigen::Isometry3d& T = m.rigf_from_rigk;
  const double dist = T.translation().norm() * mean_idepth;
  const double angle = Eigen::AngleAxisd(T.rotation()).angle() * 180.0 / M_PI;
  // frames_since_kf counts this frame: with min_frames 3 a keyframe made at frame k goes by
  // distance at frame k + 3 at the earliest, sooner only beyond far_distance or far_angle_deg.
  const KeyframeOptions& ko = options.keyframe;
  const bool young = frames_since_kf < ko.min_frames && !(angle > ko.far_angle_deg);
  const double max_dist = second_look_ahead() ? options.initial_pan_second_distance
                          : first_of_map      ? ko.first_distance
                          : young      ? std::max(ko.distance, ko.far_distance)
                                       : ko.distance;
  const bool new_kf = dist > max_dist || m.stale || turn_overlap_or_age(m, r);
  return new_kf ? MapStep::kNewKeyframe : MapStep::kRefine;
}

void Odometry::Impl::update_map(const FrameBundle& bundle, const std::vector<cv::Mat>& images,
                                MapStep step, const Motion& m_in, const FrameOracle* oracle,
                                OdometryResult& r) {
  Motion m = m_in;
  if (step == MapStep::kReinitialise || step == MapStep::kNewKeyframe) {
    // A keyframe needs every camera of its frame: the ones prepare_frame left out come now.
    const auto tu = std::chrono::steady_clock::now();
    if (const size_t bytes = frame.upload_rest(stream, images)) {
      stream.submit_and_wait();
      r.counters["bytes_uploaded"] += double(bytes);
      r.counters["submissions"] += 1;
      r.times.ms["upload"] += ms_since(tu);
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const bool oracle_depth = oracle_fields(oracle).depth;
  if (step == MapStep::kReinitialise) {
    confirm_provisional(r);  // the map they belong to ends here
    emit_keyframe();
    // The new map starts as the first one did. After a runaway the previous frame's rig
    // parameters are the diverged ones (the pan of a long run drifts through the depth/pan
    // ambiguity until the guard fires), and re-initialising with them fires it again at once:
    // restart from rest and the first-frame calibration instead. Either way the new keyframe's
    // depth comes from static stereo alone, so the next keyframe settles pan again, as the
    // first keyframe's does (docs/decisions.md, "Re-initialisation").
    if (m.runaway && !oracle_fields(oracle).theta) {
      m.theta = calibrated_rest_params(r);
      prior.reset(m.theta);
    }
    if (!oracle) pan_settled = false;
    pan_looks = 0;
    keyframes_since_pan = 0;
    make_first_keyframe(m.theta, nullptr);
    add_mapper_counters(r);
    start_keyframe(bundle, images, m.world_from_rig, m.theta, ++keyframe_id);
    ++keyframe_count;
    r.status = OdometryStatus::kReinitialised;
    r.is_keyframe = true;
  } else if (step != MapStep::kNone) {
    const bool new_kf = step == MapStep::kNewKeyframe;
    // Pan settling runs on real frames only, not on oracle runs: after the first keyframe, after
    // a re-initialisation and every pan_resettle_keyframes keyframes.
    if (new_kf && options.pan_resettle_keyframes > 0 &&
        ++keyframes_since_pan > options.pan_resettle_keyframes)
      pan_settled = false;
    const bool settled = new_kf && !pan_settled && !oracle && settle_initial_pan(m, r);
    // After a first settling with a second look ahead the keyframe stays where
    // keep_for_second_look allows (real KITTI 06 every fourth frame, 4.8 m per frame, kept it and
    // tracked the frame after 9.6 m from it, weak): this frame updates it as any other would,
    // and its frames stay provisional. Otherwise it goes now, with the first settling's pan.
    bool keep_keyframe = false;
    if (settled && second_look_ahead()) {
      keep_keyframe = keep_for_second_look(m, r);
      if (!keep_keyframe) pan_settled = true;
    }
    if (new_kf && !keep_keyframe) confirm_provisional(r);  // (the settling lists them itself)
    const auto cfr = cam_from_rig(m.theta);
    if (keep_keyframe) {
      mapper.update(frame, m.rigf_from_rigk, cfr);
      add_mapper_counters(r);
      // The next frames track against the settled depth with these updates and its variances,
      // as against any keyframe (the settling's last tracking set it without them).
      GpuFrame key(ctx, ops, rig, frame.num_levels());
      r.counters["bytes_uploaded"] += double(key.upload_and_record(stream, pending.images));
      stream.submit_and_wait();
      r.counters["submissions"] += 1;
      track_against_mapper_depth(key, theta_kf);
    } else if (new_kf) {
      // The settling left the keyframe with static stereo at the settled pan and the updates of
      // the frames it tracked again (their first updates were at the old pan); this frame,
      // tracked at the settled pan, updates it once more before it goes.
      if (settled && !oracle_depth) {
        mapper.update(frame, m.rigf_from_rigk, cfr);
        add_mapper_counters(r);
      }
      emit_keyframe();
      if (oracle_depth) {
        mapper.set_keyframe(frame, cfr);
        set_oracle_depth(oracle->inverse_depth);
      } else {
        mapper.propagate_to(frame, m.rigf_from_rigk, cfr);
      }
      start_keyframe(bundle, images, m.world_from_rig, m.theta, ++keyframe_id);
      first_of_map = false;
      ++keyframe_count;
      r.is_keyframe = true;
    } else if (!oracle_depth) {
      mapper.update(frame, m.rigf_from_rigk, cfr);
    }
    add_mapper_counters(r);
  }
  // Tracked against an unsettled first keyframe (or that keyframe after a re-initialisation):
  // the settling revises it.
  keep_provisional(images, m.world_from_rig, m.rigf_from_rigk, m.theta, oracle, r);
  r.times.ms["map"] = ms_since(t0);
  // After a re-initialisation the velocity that led to the loss is not trusted: the next frame
  // starts without one (zero motion plus the hypotheses).
  world_prev2 = m.lost ? m.world_from_rig : world_prev;
  world_prev = m.world_from_rig;
  velocity_known = !m.lost;
  theta_prev = m.theta;
  r.world_from_rig = m.world_from_rig;
  r.rig_params = m.theta;
}

}  // namespace flexvo
