// Trajectory evaluation against ground truth: association, Umeyama alignment, ATE, RPE (TUM),
// KITTI-devkit segment errors, end-point drift, loop gap and rig parameter errors.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "vo/io/trajectory_io.h"

namespace flexvo {

enum class Alignment { kNone, kSe3, kSim3 };

// "none", "se3", "sim3"; throws flexvo::Error naming `field` for anything else.
Alignment parse_alignment(const std::string& name, const std::string& field = "--align");
const char* alignment_name(Alignment alignment);

// gt_from_est as a similarity: p_gt = scale * rotation * p_est + translation.
struct Similarity3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * rotation * p + translation; }
  // The pose world_gt_from_body of an estimated world_est_from_body: rotation composed, the
  // position mapped (the body frame itself is not rescaled).
  Eigen::Isometry3d apply(const Eigen::Isometry3d& world_est_from_body) const;
};

// Least-squares similarity (Umeyama 1991) that maps `est` onto `gt` (same length). kSe3 fixes
// scale = 1, kNone returns the identity. Needs at least 3 non-collinear points for a unique
// rotation; with fewer (or collinear) points the rotation is the closest one the SVD gives.
// Throws flexvo::Error when the lengths differ or there are no points.
Similarity3 umeyama_alignment(const std::vector<Eigen::Vector3d>& est,
                              const std::vector<Eigen::Vector3d>& gt, Alignment alignment);

// Pairs of poses (world_from_body) of the same instant.
struct AssociatedPoses {
  std::vector<int64_t> timestamps_ns;  // the ground truth's stamps
  std::vector<Eigen::Isometry3d> gt;
  std::vector<Eigen::Isometry3d> est;
  size_t gt_count = 0;   // poses in the inputs before association
  size_t est_count = 0;
};

// Index association: pose i with pose i. Throws flexvo::Error naming `gt_name`/`est_name` and
// both counts when the lengths differ.
AssociatedPoses associate_by_index(const std::vector<StampedPose>& gt,
                                   const std::vector<StampedPose>& est, const std::string& gt_name,
                                   const std::string& est_name);

// Timestamp association as TUM's associate.py: every estimated pose takes the nearest unused
// ground-truth pose within `max_diff_ns`, closest pairs first. Poses without a partner are
// dropped (their number is in the counts). Throws flexvo::Error naming both inputs when fewer
// than 2 pairs remain.
AssociatedPoses associate_by_time(const std::vector<StampedPose>& gt,
                                  const std::vector<StampedPose>& est, int64_t max_diff_ns,
                                  const std::string& gt_name, const std::string& est_name);

// Cumulative path length along the positions: [0, |p1 - p0|, ...].
std::vector<double> path_distances(const std::vector<Eigen::Isometry3d>& poses);

struct ErrorStats {
  double rmse = 0, mean = 0, median = 0, max = 0;
  size_t count = 0;
};
ErrorStats error_stats(const std::vector<double>& errors);

// RPE as TUM's evaluate_rpe.py: E_i = (gt_i^-1 gt_j)^-1 (est_i^-1 est_j) for every i, with j the
// next frame (by frames) or the first frame whose ground-truth path distance from i is at least
// delta_m (by distance); translation |t(E_i)| (m) and rotation angle(E_i) (deg).
struct RpeResult {
  ErrorStats translation_m;
  ErrorStats rotation_deg;
  std::vector<double> translation_errors_m;  // per pair, in order of i
};

struct SegmentErrors {
  double length_m = 0;
  size_t count = 0;
  double t_err_percent = 0;   // mean translation error over the segment length, %
  double r_err_deg_per_m = 0;  // mean rotation error over the segment length
};

struct KittiErrors {
  std::vector<SegmentErrors> per_length;  // only the lengths that fit the path
  size_t count = 0;                        // all segments together
  double t_err_percent = 0;                // mean over all segments (the devkit's average)
  double r_err_deg_per_m = 0;
  int step_frames = 10;
};

// The KITTI devkit's segment lengths are 100, 200, ..., 800 m. For a path shorter than 800 m
// they fit badly (no or few segments), so the lengths become L, 2L, ..., 8L with L the largest
// of 0.01, 0.02, 0.05, 0.1, ... (1-2-5 steps) m such that 8L <= path length. Paths of at least
// 800 m keep the devkit's lengths.
std::vector<double> kitti_segment_lengths(double path_length_m);

struct EvalOptions {
  Alignment alignment = Alignment::kSe3;
  // RPE "over a distance": <= 0 picks the largest 1-2-5 value (m) not above 10% of the path.
  double rpe_delta_m = 0;
  // KITTI first-frame step: the devkit's 10; sequences with fewer than 200 frames use 1 so
  // that short runs still give many segments.
  int kitti_step_frames = 10;
  // Lengths for the segment errors; empty: kitti_segment_lengths(path length).
  std::vector<double> kitti_lengths_m;
};

struct TrajectoryEval {
  Alignment alignment = Alignment::kSe3;
  Similarity3 gt_from_est;
  size_t frames = 0;          // associated pairs
  double path_length_m = 0;   // ground truth
  ErrorStats ate_m;
  std::vector<double> ate_errors_m;         // per pair, after alignment
  std::vector<Eigen::Vector3d> est_aligned;  // positions after alignment
  RpeResult rpe_frame;
  double rpe_delta_m = 0;
  RpeResult rpe_distance;
  KittiErrors kitti;
  double drift_percent = 0;
  bool is_loop = false;                    // GT end within 1% of the path length of its start
  std::optional<double> loop_gap_percent;  // set when is_loop
};

// All trajectory figures of one associated pair of trajectories. With kSim3 the estimate's
// scale from the alignment also scales its relative motions (RPE, KITTI errors, drift, loop
// gap), as evo does with --correct_scale; with kSe3/kNone they use the estimate as it is.
// Drift: the estimate re-anchored at the first ground-truth pose, then the distance between the
// last positions over the ground-truth path length, in %. Loop gap: the distance between the
// first and last estimated positions over the ground-truth path length, in %.
TrajectoryEval evaluate_trajectory(const AssociatedPoses& poses, const EvalOptions& options = {});

// KITTI devkit segment errors (evaluate_odometry.cpp's calcSequenceErrors): for every first
// frame (every step_frames) and length, the last frame is the first one whose ground-truth path
// distance exceeds the first's by the length; error pose (est_delta^-1 gt_delta), translation
// norm and rotation angle divided by the length. `est_scale` multiplies estimated translations.
KittiErrors kitti_segment_errors(const std::vector<Eigen::Isometry3d>& gt,
                                 const std::vector<Eigen::Isometry3d>& est,
                                 const std::vector<double>& lengths_m, int step_frames,
                                 double est_scale = 1.0);

RpeResult relative_pose_error(const std::vector<Eigen::Isometry3d>& gt,
                              const std::vector<Eigen::Isometry3d>& est, double delta_m,
                              double est_scale = 1.0);  // delta_m <= 0: next frame

// A table of rig parameters over time (CSV "timestamp,<name>,...[,<name>_sigma,...]", seconds
// and degrees; the optional sigma columns, as `flexvo run` writes them, hold each value's
// posterior 1-sigma and may be empty in a row).
struct ParamTable {
  std::vector<std::string> names;
  std::vector<int64_t> timestamps_ns;
  std::vector<std::vector<double>> rows;  // degrees, rows[i][k] belongs to names[k]
  // Empty without sigma columns; else sigma_rows[i][k] (degrees, NaN where the row has none).
  std::vector<std::vector<double>> sigma_rows = {};
};

// Throws flexvo::Error naming the file and line (or column) for a missing file, a header that
// does not start with "timestamp", a row with a different number of values or a non-number.
// A column "<name>_sigma" after the value column <name> is a sigma column, not a parameter.
ParamTable read_param_table(const std::filesystem::path& path);
void write_param_table(const std::filesystem::path& path, const ParamTable& table);

struct ParamEval {
  std::map<std::string, double> rmse_deg;  // one entry per ground-truth parameter
  // Ground-truth parameters the estimate does not have: compared against 0 (the rest value of
  // every model), i.e. the error of holding the rig at its calibration (a `rigid` run).
  std::vector<std::string> assumed_rest;
  size_t frames = 0;  // rows associated by timestamp
};

// RMS error per ground-truth parameter over the rows whose timestamps match within
// `max_diff_ns`. Throws flexvo::Error when no row matches.
ParamEval evaluate_rig_params(const ParamTable& est, const ParamTable& gt, int64_t max_diff_ns);

// The rotation of each camera c >= 1 relative to camera 0 (cam_c_from_cam0), from the estimate's
// rig model and parameters against the truth's: an error that means the same whatever the two
// models are (a stereo3 run scored against free_rotation truth, whose parameters share no name).
// The estimate's model is the one of rigid, stereo5, stereo3, free_rotation whose parameter
// names are est.names (in order). rmse_deg is keyed by camera c's name; est_model is empty, and
// nothing scored, where no model has those names.
struct RelativeRotationEval {
  std::map<std::string, double> rmse_deg;
  std::string est_model;
  size_t frames = 0;
};
RelativeRotationEval evaluate_relative_rotations(const ParamTable& est, const ParamTable& gt,
                                                 const std::string& gt_model, const Rig& rig,
                                                 int64_t max_diff_ns);

}  // namespace flexvo
