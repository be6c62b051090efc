// Tracking (§3.2): Levenberg-Marquardt over the rig motion rigf_from_rigk (6), the frame's rig
// parameters theta (k, from the rig model) and affine brightness (2 per pair), coarse to fine,
// against a keyframe with known inverse depth, over any set of camera pairs.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "rigs/rig_model.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "vo/camera_pairs.h"
#include "vo/frame.h"
#include "vo/keyframe_points.h"
#include "vo/track_options.h"

namespace flexvo {

class TrackKernels;

// ok: valid_share >= ok_valid_share and residual_rms <= ok_rms; weak: valid_share >=
// weak_valid_share and residual_rms <= weak_rms; lost: anything else, or no valid point.
enum class TrackStatus { kOk, kWeak, kLost };
const char* track_status_name(TrackStatus status);  // "ok", "weak", "lost"

// Gaussian prior on the frame's rig parameters (radians): mean and information (inverse
// covariance), added to the normal equations at every level (vo/rig_prior.h builds it).
struct RigPrior {
  Eigen::VectorXd mean;
  Eigen::MatrixXd information;
};

struct TrackResult {
  Eigen::Isometry3d rigf_from_rigk = Eigen::Isometry3d::Identity();
  Eigen::VectorXd theta;            // after the rig model's post_step
  Eigen::VectorXd theta_optimized;  // as the LM left it (before post_step)
  // Posterior covariance of theta (radians^2): noise_sigma^2 times the theta block of the
  // inverse of the finest level's normal matrix (prior included). k x k.
  Eigen::MatrixXd theta_covariance;
  std::vector<Eigen::Vector2d> brightness;  // (a, b) per tracked pair, r = I_j - (a I_i + b)
  std::vector<CameraPair> pairs;            // the tracked pairs, same order
  int iterations = 0;                       // LM iterations over all levels (incl. rejected)
  std::vector<int> iterations_per_level;    // finest level descended first
  double residual_rms = 0;  // sqrt(robust energy / valid points) at the finest level
  double valid_share = 0;   // valid points / points of all pairs at the finest level
  TrackStatus status = TrackStatus::kLost;
  double gpu_ms = 0;   // sum of the GPU stage times (NaN-free; 0 without timestamps)
  double wall_ms = 0;  // wall time of track()
  int submissions = 0;         // one per LM evaluation (all pairs of a level in each)
  int dispatches = 0;          // kernel dispatches over all submissions
  double points_evaluated = 0;  // keyframe points warped over all submissions (all pairs)
};

// Constant-velocity guess of rignext_from_rigk: the motion from prev2 to prev repeats once.
Eigen::Isometry3d constant_velocity_guess(const Eigen::Isometry3d& world_from_rig_prev2,
                                          const Eigen::Isometry3d& world_from_rig_prev,
                                          const Eigen::Isometry3d& world_from_rig_keyframe);

class Tracker {
 public:
  // Throws flexvo::Error for invalid options (naming the field) or pairs the rig does not have.
  Tracker(vk::Context& ctx, const Rig& rig, RigModel& model, const TrackerOptions& options);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // Selects the keyframe's points (per camera and level) and uploads them. inv_depth_per_cam:
  // level-0 inverse depth per camera (CV_32F, NaN = none), kept plain on the host so the depth
  // mapper can hand over its maps. theta_kf: the keyframe's rig parameters. Resets brightness.
  // var_per_cam: the variance of each inverse depth (same maps' size), for the depth-variance
  // weighting (TrackerOptions::depth_variance_weighting); empty: every point counts as certain.
  // image_cache: see KeyframePoints (for a caller that sets one keyframe's images again and
  // again with other depth).
  void set_keyframe(const GpuFrame& keyframe, const std::vector<cv::Mat>& inv_depth_per_cam,
                    const Eigen::VectorXd& theta_kf, const std::vector<cv::Mat>& var_per_cam = {},
                    KeyframeImageCache* image_cache = nullptr);

  // prior: optional Gaussian prior on theta (without one, a parameter the tracked pairs cannot
  // see is held only by the LM damping). start_level >= 0 starts the coarse-to-fine descent at
  // that pyramid level instead of the coarsest (a retry from a guess that is already close,
  // which the coarsest levels could pull into a wrong basin). end_level >= 0 stops the descent
  // after that level instead of finest_level (never finer than finest_level); the result's
  // residual, status and covariance are that level's.
  TrackResult track(const GpuFrame& frame, const Eigen::Isometry3d& rigf_from_rigk_guess,
                    const Eigen::VectorXd& theta_guess, const RigPrior* prior = nullptr,
                    int start_level = -1, int end_level = -1);
  // The affine brightness per pair that the next track() starts from: each track() that is not
  // lost leaves its own result there. A caller that tracks one frame several times (retries,
  // hypotheses) and keeps one result puts that result's back with set_brightness.
  const std::vector<Eigen::Vector2d>& brightness() const { return brightness_; }
  void set_brightness(const std::vector<Eigen::Vector2d>& brightness);
  // Mean robust photometric energy per valid point of one pose at one level (no LM) against
  // the frame of the last track() call (not copied again): used to compare starting
  // hypotheses on a coarse level. The evaluation's work is added to *work when given.
  double energy_at(int level, const Eigen::Isometry3d& rigf_from_rigk,
                   const Eigen::VectorXd& theta, TrackResult* work = nullptr);

  const TrackerOptions& options() const { return options_; }
  const std::vector<CameraPair>& pairs() const { return pairs_; }
  const KeyframePoints& keyframe_points() const { return points_; }
  const Eigen::VectorXd& keyframe_theta() const { return theta_kf_; }

 private:
  struct State {
    Eigen::Isometry3d rigf_from_rigk;
    Eigen::VectorXd theta;
    std::vector<Eigen::Vector2d> brightness;
  };
  struct Evaluation {
    Eigen::MatrixXd H;
    Eigen::VectorXd g;
    double energy = 0, count = 0, points = 0;
    double prior_energy = 0;  // noise_sigma^2 * (theta - mean)^T information (theta - mean)
    double total() const { return count > 0 ? (energy + prior_energy) / count : INFINITY; }
  };
  Evaluation evaluate(const GpuFrame& frame, int level, const State& state, TrackResult& result,
                      const RigPrior* prior);
  // Several states in one submission (the same sums as one evaluate() each).
  std::vector<Evaluation> evaluate_many(const GpuFrame& frame, int level,
                                        const std::vector<const State*>& states,
                                        TrackResult& result, const RigPrior* prior);

  vk::Context& ctx_;
  const Rig& rig_;
  RigModel& model_;
  TrackerOptions options_;
  std::vector<CameraPair> pairs_;
  std::unique_ptr<TrackKernels> kernels_;
  vk::Stream stream_;
  KeyframePoints points_;
  Eigen::VectorXd theta_kf_;
  std::vector<Eigen::Vector2d> brightness_;
  bool has_keyframe_ = false;
  bool frame_recorded_ = false;
  const GpuFrame* tracked_frame_ = nullptr;  // the frame of the last track()
};

}  // namespace flexvo
