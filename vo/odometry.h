// The odometry facade: static-stereo initialisation, tracking against the keyframe, keyframe
// decision, depth update or propagation plus static stereo (docs/DESIGN.md, "Data flow").
//
// Threading contract: an Odometry is used from one thread at a time (track() is synchronous:
// it returns once the GPU work of the frame is done). Observer hooks are called on that thread,
// from inside track(); the maps they receive are copies the observer may keep. Several
// Odometry objects may live on one vk::Context only if each is driven from its own thread and
// the context's queue is not shared concurrently (use one context per thread to be safe).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "rigs/rig_model.h"
#include "runtime/context.h"
#include "vo/camera_pairs.h"
#include "vo/frame.h"
#include "vo/mapper.h"
#include "vo/rig_prior.h"
#include "vo/track_options.h"
#include "vo/tracker.h"

namespace flexvo {

struct KeyframeOptions {
  // New keyframe when |translation since the keyframe| * mean keyframe inverse depth exceeds
  // `distance` (LSD-SLAM's scale-free distance), when the rotation exceeds `angle_deg`, when
  // the share of valid tracked points falls below `min_valid_share`, or after `max_frames`.
  double distance = 0.12;  // docs/decisions.md, "Keyframe distance"
  // The same rule for the first keyframe of a map (the first frame's, or a re-initialisation's),
  // whose depth is static stereo alone and whose replacement settles pan ("Initial pan").
  double first_distance = 0.12;
  // A keyframe (not a map's first) gets min_frames frames of temporal stereo before the
  // distance rule replaces it, unless it is already beyond far_distance or has turned by more
  // than far_angle_deg: at driving speed (about 1 m per frame) `distance` alone made a keyframe
  // of nearly every frame, each with one temporal observation before its depth was propagated;
  // in a turn the overlap goes faster, and the rule is not held back there (docs/decisions.md,
  // "Keyframe distance"). 1: off.
  int min_frames = 3;
  double far_distance = 0.3;
  double far_angle_deg = 4.0;
  // A new keyframe when the frame's residual RMS exceeds rms_ratio times the median of the
  // last tracked frames' (the reference of OdometryOptions::suspect_rms_ratio; 0: off; else
  // > 1): the residual grows with the distance from the keyframe, and a keyframe replaced
  // before a frame is suspect by that ratio keeps the tracking against it trustworthy. 1.25
  // lies between 1 and suspect_rms_ratio's 1.5; the one value measured (docs/decisions.md,
  // "Keyframe by residual growth").
  double rms_ratio = 1.25;
  // The other three are untuned (set with the first odometry).
  double angle_deg = 8.0;
  double min_valid_share = 0.5;
  int max_frames = 30;
};

struct OdometryOptions {
  // Rig model (§3.3): rigid, stereo5, stereo3, free_rotation; "auto" = stereo3 for two
  // cameras, rigid otherwise. stereo3 is the paper's final stereo model (stereo5 shears, §3.3,
  // Fig. 5); the paper tracked its 6-camera rig as rigid (Fig. 12).
  std::string rig_model = "auto";
  // stereo3's pan low-pass (eqs. 8-10; the paper uses 0.1). 0 turns the correction off: it
  // pulls pan towards the calibration, which removes a real slow pan flex (docs/decisions.md,
  // "Pan correction off"). The one default is RigModelOptions'.
  double pan_lambda = RigModelOptions{}.pan_lambda;
  // Camera pairs (docs/DESIGN.md presets or lists). `pairs` sets tracking and mapping at once
  // ("all+S": track and map all pairs, static stereo at keyframes); tracking_pairs /
  // mapping_pairs override it when not empty. all+S: cross-camera pairs see the flex that L2L
  // cannot (§4.2; docs/decisions.md, "Rig-parameter prior"); L2L is all one camera has.
  std::string pairs = "auto";  // auto: all+S for several cameras, L2L for one
  std::string tracking_pairs;
  std::string mapping_pairs;
  // 6: real KITTI 06 is tracked from a 39x12 level, which converges on the first frames from a
  // zero-motion guess (docs/decisions.md, "Pyramid levels"). Capped per rig so the coarsest
  // level keeps >= 10 px in its smaller dimension (kitti-like 620x188: 5 levels).
  int pyramid_levels = 6;
  // Processing resolution: every camera's image is resampled to round(image_scale * size)
  // (area average; distorted cameras are undistorted first) and the whole pipeline runs on
  // that pinhole rig (pinhole_rig() and the keyframe maps are at that size). 1: the images as
  // given. A speed option: 0.5 makes real KITTI about 4 times faster, at some accuracy
  // (README, "Options that trade speed for accuracy"; docs/decisions.md, "Image scale").
  double image_scale = 1.0;
  KeyframeOptions keyframe;
  // Prior on the rig parameters inside tracking (vo/rig_prior.h).
  RigPriorOptions rig_prior;
  // When a frame tracks weak or lost from the constant-velocity guess, further starting
  // points (zero motion, double and half the velocity, rotations of +-hypothesis_angle_deg
  // about each rig axis) are scored on a coarse level and the best are tracked in full; the
  // best result is kept. 0 turns this off. Both values are untuned: docs/decisions.md ("Wrong
  // basins") measures the retry they belong to, not them.
  int max_hypotheses = 3;
  double hypothesis_angle_deg = 2.0;
  // A frame without velocity (the first of a map), and one that every start above leaves weak,
  // lost or suspect, is also tracked from the pose of ORB corners matched to the keyframe's
  // camera 0 and lifted with its depth (RANSAC PnP; vo/feature_start.h): a start that does not
  // depend on how far the rig moved. docs/decisions.md, "Feature start".
  bool feature_start = true;
  // A result that converged with residual_rms above suspect_rms_ratio times the median of the
  // last 9 tracked frames' is treated as a possible wrong basin (the fixed tracker.ok_rms
  // cannot tell: real sensors sit at 10-15, synthetic images at 5-8): the hypotheses above are
  // tried, and when the best is still that far above, the frame is reported weak and neither
  // refines depth nor becomes a keyframe. A lasting rise (a darker street) enters the median
  // within 5 frames. 0 turns this off. See docs/decisions.md, "Wrong basins".
  double suspect_rms_ratio = 1.5;
  // A weak, lost or suspect result is first tracked again from the same guess starting at
  // this pyramid level (skipping the coarsest levels, whose wide basins are what pull a close
  // guess away at 1 m and 3 deg per frame). -1 turns this off.
  int retry_level = 2;
  // Static stereo cannot tell pan (toe-in) from an inverse-depth offset, so the first
  // keyframe keeps the calibration's pan; a rig already bent there starts with a depth error
  // that pan and depth then keep between them. When the first keyframe is replaced (the rig
  // has moved: temporal parallax), its static stereo is redone for pans within
  // +-initial_pan_range_deg of the estimate and the pan whose depth tracks the current frame
  // with the lowest photometric error is kept (the paper's observation: the error is always
  // lowest at the right pan). 0 turns this off. Rig models without a pan parameter skip it.
  // Both untuned: +-1 deg spans the paper's 0.56-deg bend at 1 g (§1); the fine grid of a fifth
  // of the step is what settles the pan (docs/decisions.md, "Initial pan"). Where the error is
  // lowest at an end of the range, the grid walks on beyond it (as far as the runaway guard,
  // rig_prior.max_sigmas), for a rig bent further at the first frame.
  double initial_pan_range_deg = 1.0;
  double initial_pan_step_deg = 0.25;
  // Beyond the coarse grid (as walked), a sparse scan at twice its step out to
  // +-initial_pan_wide_deg, whose candidates count only where they keep initial_pan_wide_share
  // of the valid share of the candidate at the current pan, and where static stereo searched at
  // the best of them tracks with a lower error than searched at the grid's minimum (a rig bent
  // by 2-3 deg whose error is flat over the grid itself; docs/decisions.md, "Rigs bent beyond
  // the range"). 0: off.
  double initial_pan_wide_deg = 3.0;
  double initial_pan_wide_share = 0.9;
  // A second look: after the first settling the map's first keyframe stays until this
  // scale-free distance (keyframe.distance's measure), and the frame that replaces it settles
  // the pan again, on the fine grid about the first result, from a start tracked against the
  // settled depth: twice the first settling's baseline. Only with a tracking pair between two
  // cameras (all, LR2LR; not L2L or intra), and only where no turn, low overlap or age
  // replaces the keyframe and its next frame comes within keyframe.far_distance. 0: one settling, the
  // keyframe replaced at keyframe.first_distance. 0.24 is twice first_distance, the one value
  // measured (docs/decisions.md, "Initial pan").
  double initial_pan_second_distance = 0.24;
  // The same settling again when this many keyframes have been made since the last one (0:
  // only after the first keyframe and after a re-initialisation). Propagated depth carries the
  // pan it was made with, so pan drifts over a long run (a 128x128 soak: 0.5 deg after 200
  // keyframes, 2-3 deg after 400, until the runaway guard fires); 50 keyframes bound that drift
  // and no sequence shorter than that is touched (docs/decisions.md, "Re-initialisation").
  int pan_resettle_keyframes = 50;
  TrackerOptions tracker;
  MapperOptions mapper;
  // Estimate the first frame's rig parameters from its static pairs' epipolar geometry before
  // the first static stereo (instead of starting from the calibration at rest): a flexible rig
  // is already bent there (docs/decisions.md, "First-frame calibration"). No effect for rigid
  // rigs (no parameters).
  bool calibrate_first_frame = true;
  // Seed of the random initial depth of one-camera rigs: fixed so that runs repeat; the value
  // itself is arbitrary.
  uint32_t seed = 1;

  // Throws flexvo::Error naming `source` and the first bad field.
  void validate(const std::string& source = "options") const;
  // Reads a YAML file (keys as printed by print()); unknown keys and out-of-range values are
  // errors naming the file and the key.
  static OdometryOptions from_yaml(const std::filesystem::path& path);
  // Applies one "key=value" (dotted keys, e.g. tracker.huber_k=2).
  void set(const std::string& key, const std::string& value, const std::string& source);
  // Every option as used, one "key: value" per line.
  void print(std::ostream& out) const;
};

enum class OdometryStatus { kInitialising, kOk, kWeak, kLost, kReinitialised };
const char* odometry_status_name(OdometryStatus status);

// The pairs the odometry maps with for a rig of `num_cameras`: options.mapping_pairs, or else
// options.pairs ("auto": all+S for two or more cameras, L2L for one). Checks the tracking
// pairs too, first, as the Odometry does: throws flexvo::Error naming "tracking_pairs" or
// "mapping_pairs" for a bad list. What check_rig_fits_device needs before an Odometry.
PairConfig odometry_mapping_pairs(const OdometryOptions& options, int num_cameras);

struct StageTimes {
  std::map<std::string, double> ms;  // wall ms per stage: upload, calibrate, track, map, keyframe
};

// An earlier frame's estimate, revised (or confirmed unchanged) by a later frame.
struct RevisedEstimate {
  int64_t timestamp_ns = 0;
  Eigen::Isometry3d world_from_rig = Eigen::Isometry3d::Identity();
  Eigen::VectorXd rig_params;        // radians
  Eigen::VectorXd rig_params_sigma;  // as the frame's own result had it
  bool changed = false;              // false: confirmed as the frame reported it
};

struct OdometryResult {
  OdometryStatus status = OdometryStatus::kInitialising;
  int64_t timestamp_ns = 0;
  Eigen::Isometry3d world_from_rig = Eigen::Isometry3d::Identity();
  Eigen::VectorXd rig_params;                // radians, in the rig model's parameterisation
  // Posterior standard deviation of each rig parameter (radians), from the inverse of the
  // tracker's normal matrix with the rig-parameter priors; same size as rig_params.
  Eigen::VectorXd rig_params_sigma;
  std::vector<Eigen::Vector2d> brightness;   // (a, b) per tracked pair
  bool is_keyframe = false;
  int keyframe_id = -1;                      // index of the keyframe tracked against
  int iterations = 0;
  double residual_rms = 0;
  double valid_share = 0;
  StageTimes times;
  double total_ms = 0;
  // Provisional: this frame was tracked against a map whose first keyframe's pan is not settled
  // yet (initial_pan_range_deg; with a second look, initial_pan_second_distance, until that
  // look), or is that keyframe's own frame (whose pose, the map's origin, stays), so a later
  // frame revises its pose and rig parameters: at most
  // kMaxProvisionalFrames later, each provisional frame appears once in a later result's
  // `revised`, in time order, re-tracked against the settled keyframe (changed) or as it was
  // (where the map ends first, or the re-tracking fails). A stream that ends before that leaves
  // the frame's own result standing.
  // A result that is not provisional comes only after every earlier provisional frame has been
  // so listed (by it or before it). Trajectory writers hold a provisional frame's line until
  // then (flexvo run does); a live display may draw it at once and move it.
  static constexpr int kMaxProvisionalFrames = 8;
  bool provisional = false;
  std::vector<RevisedEstimate> revised;
  // Device-independent work of this frame (points evaluated, LM iterations per level, pixels
  // searched and samples per searched pixel per pair kind, dispatches, submissions, bytes
  // uploaded and read back): the cost from which a device's time can be predicted.
  std::map<std::string, double> counters;
};

struct KeyframeEvent {
  int id = 0;
  int frame_index = 0;
  int64_t timestamp_ns = 0;
  Eigen::Isometry3d world_from_rig;
  Eigen::VectorXd rig_params;
  std::vector<Eigen::Isometry3d> cam_from_rig;
  std::vector<cv::Mat> images;         // CV_8UC1 per camera
  std::vector<cv::Mat> inverse_depth;  // CV_32F per camera, NaN where none
  std::vector<cv::Mat> variance;       // CV_32F per camera, NaN where none
};

// No-op hooks; a SLAM back end or viewer overrides what it needs.
class OdometryObserver {
 public:
  virtual ~OdometryObserver() = default;
  // A keyframe is finished (its depth will no longer change): called when the next keyframe
  // replaces it, and by finish() for the last one. The event's images and maps are the
  // observer's to keep: the odometry never writes into them again (a cv::Mat copy shares them).
  virtual void on_keyframe(const KeyframeEvent&) {}
  virtual void on_frame(const OdometryResult&) {}
};

// Ground truth the evaluation modes feed in (oracle runs): any field left empty is estimated.
struct FrameOracle {
  std::optional<Eigen::Isometry3d> world_from_rig;
  std::optional<Eigen::VectorXd> rig_params;
  std::vector<cv::Mat> inverse_depth;  // per camera, used when a keyframe is made
};

class Odometry {
 public:
  Odometry(vk::Context& ctx, const Rig& rig, const OdometryOptions& options,
           OdometryObserver* observer = nullptr);
  ~Odometry();

  // Processes one bundle (one CV_8UC1 image per camera, timestamps increasing). Throws
  // flexvo::Error for images that do not match the calibration or timestamps out of order.
  OdometryResult track(const FrameBundle& bundle, const FrameOracle* oracle = nullptr);
  // Hands the current keyframe to the observer.
  void finish();

  const RigModel& rig_model() const;
  // The rig as the pipeline sees it: distorted cameras replaced by their pinhole targets.
  const Rig& pinhole_rig() const;
  const OdometryOptions& options() const;
  int keyframe_count() const;

 private:
  struct Impl;  // all of the odometry's state, and the steps of track()
  std::unique_ptr<Impl> impl_;
};

}  // namespace flexvo
