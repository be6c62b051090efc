// Options of semi-dense point selection and of the tracker (§3.2), every field with its
// documented default; validate(prefix) names the first bad field (vo/option_check.h).
#pragma once

#include <string>

#include "vo/option_check.h"

namespace flexvo {

struct PointSelectOptions {
  // Blocks (in pixels of the level being selected) over which the adaptive gradient threshold
  // is computed: threshold = max(min_gradient, median |grad| of the block + gradient_offset),
  // smoothed over the 3x3 neighbouring blocks (as DSO does), so weakly textured regions still
  // contribute their relatively strongest pixels. 16 px is untuned (DSO's blocks are 32 px).
  int block_size = 16;
  double gradient_offset = 7.0;  // intensity units per pixel, DSO's setting_minGradHistAdd
  // The floor of 4 is untuned.
  double min_gradient = 4.0;     // absolute floor of |grad|, below it a pixel is never taken
  // A block whose pixels all fail the threshold still gives its strongest pixel if that one
  // has at least min_gradient (keeps some constraint in flat regions).
  bool keep_block_best = true;
  // A level-l inverse depth pools the valid level-(l-1) children; children whose inverse
  // depths differ by more than this fraction of the largest are a depth edge and give NaN.
  // 0.1 is untuned.
  double max_depth_spread = 0.1;

  // Throws flexvo::Error "<prefix><field>: what is wrong" for the first bad field.
  void validate(const std::string& prefix) const {
    check_option(!(block_size < 2), prefix + "block_size",
                 "must be >= 2, got " + std::to_string(block_size));
    check_option(min_gradient >= 0, prefix + "min_gradient", "must be >= 0");
    check_option(gradient_offset >= 0, prefix + "gradient_offset", "must be >= 0");
    check_option(max_depth_spread > 0, prefix + "max_depth_spread", "must be > 0");
  }
};

struct TrackerOptions {
  PointSelectOptions points;
  // Which (keyframe camera, frame camera) pairs are tracked (f_t of eq. 4): a preset of
  // vo/camera_pairs.h (L2L, intra, all, each optionally +S) or a list like "0-0,0-1".
  // "all", as the paper tracks flexible rigs (LR2LR, §4.2); the odometry sets it from its pairs.
  std::string tracking_pairs = "all";
  // Pyramid levels used, coarse to fine: from min(levels, frame levels) - 1 down to
  // finest_level. 6 levels: a 1241x376 image is tracked from 39x12 up, which converges from a
  // zero-motion guess at 1.2 m/frame (docs/decisions.md, "Pyramid levels").
  int levels = 6;
  // 0: down to full resolution, whose fine details give the exact final alignment (§3.1).
  int finest_level = 0;
  // LM iterations per level (coarse levels are cheap; the fine ones matter for accuracy).
  // 30 is an untuned cap.
  int max_iterations = 30;
  // Level done when the relative decrease of the mean robust energy of an accepted step is
  // below this, or when the step is below min_step (metres / radians / brightness units).
  // Both untuned.
  double convergence_eps = 1e-5;
  double min_step = 1e-7;
  // LM damping: (H + lambda diag(H)) delta = -g, lambda divided by lambda_down after an
  // accepted step and multiplied by lambda_up after a rejected one. All four untuned: a small
  // initial_lambda starts close to Gauss-Newton, and a level ends once lambda passes max_lambda.
  double initial_lambda = 1e-4;
  double lambda_down = 4.0;
  double lambda_up = 8.0;
  double max_lambda = 1e8;
  // On levels with at most this many keyframe points (over all pairs), each LM submission also
  // evaluates the step the next, larger lambda would take, so that a rejected step costs no
  // further submission. The results are the same bit for bit (each pair's sums come from their
  // own workgroups); only the cost moves: a submission and read-back saved per rejected step,
  // twice the points evaluated per step. Coarse levels are almost all submission cost
  // (llvmpipe, KITTI 06: 0.4-0.5 ms per evaluation at levels 3-5, 5.6 ms at level 0), and
  // there about as many steps are rejected as accepted. 0: off.
  int speculate_max_points = 4096;
  // Robust weighting: Huber threshold = huber_k * noise_sigma (intensity units), noise_sigma
  // the expected photometric noise of one residual (sensor noise plus interpolation).
  // 4 and 1.5 are LSD-SLAM's (cameraPixelNoise2 = 4*4; Huber threshold huber_d / 2 = 1.5 sigma).
  double noise_sigma = 4.0;
  double huber_k = 1.5;
  // Affine brightness r = I_j - (a I_i + b), one (a, b) per enabled pair (so cameras with
  // different exposures stay independent; with L2L/intra that is one per frame camera).
  // On, as in LSD-SLAM's tracking (useAffineLightningEstimation).
  bool estimate_brightness = true;
  // Weights residuals by their point's depth certainty, as LSD-SLAM does (its eqs. 13-14): the
  // residual's variance is noise_sigma^2 + (d r / d inverse depth)^2 * variance, so a point
  // whose depth is still uncertain counts for less (the Huber weight stays that of the raw
  // residual). "cross": on the pairs of two different cameras, whose residuals re-measure the
  // static stereo that made the depth and pull the rig parameters with its errors; "all": on
  // every pair, which on real KITTI with L2L starves the forward translation of the only
  // residuals that measure it; "off". docs/decisions.md, "Depth-variance weighting".
  std::string depth_variance_weighting = "cross";
  // Runs the rig model's post_step (stereo3's pan correction) after each tracked frame. On:
  // pan_lambda decides whether it acts (0 by default; docs/decisions.md, "Pan correction off").
  bool apply_post_step = true;
  // Quality: status ok when valid_share >= ok_valid_share and residual_rms <= ok_rms, weak
  // when valid_share >= weak_valid_share (and residual_rms <= weak_rms), lost otherwise.
  // ok_valid_share 0.3, below the keyframe's min_valid_share: the share measures overlap with
  // the keyframe, which the keyframe decision acts on (docs/decisions.md, "Wrong basins").
  double ok_valid_share = 0.3;
  double weak_valid_share = 0.2;  // untuned
  // ok_rms = weak_rms: an absolute residual threshold is a property of the sensor (real KITTI
  // converges at 7-17, synthetic images at 5-8), so a wrong basin is told by the residual
  // relative to the recent frames' (OdometryOptions::suspect_rms_ratio); the absolute bound
  // only marks what no converged track gives (docs/decisions.md, "Wrong basins").
  double ok_rms = 20.0;    // intensity units
  double weak_rms = 20.0;  // intensity units
  // Workgroup size of the residual kernel (power of two); 128 is a multiple of the usual
  // subgroup sizes (32, 64), and auto's subgroup reduction takes workgroups up to 256.
  int workgroup_size = 128;
  // Points each invocation of the residual kernel sums before the workgroup reduction; 0 is
  // the device's choice (points_per_invocation_for): 16 on a CPU device such as lavapipe,
  // where the reduction's barrier and subgroup sums cost as much as the points they sum, 4 on
  // a GPU, where the workgroups must stay many (docs/decisions.md, "Points per invocation").
  int points_per_invocation = 0;
  // Workgroup reduction: "auto" (subgroup where the device has subgroup arithmetic and the
  // workgroup has <= 256 invocations, else shared memory), "subgroup", "shared".
  std::string reduction = "auto";

  // Throws flexvo::Error "<prefix><field>: what is wrong" for the first bad field (the
  // Tracker's prefix is "tracker options: ", the odometry's "<source>: tracker.").
  void validate(const std::string& prefix) const {
    points.validate(prefix + "points.");
    check_option(!tracking_pairs.empty(), prefix + "tracking_pairs", "must not be empty");
    check_option(!(levels < 1), prefix + "levels", "must be >= 1, got " + std::to_string(levels));
    check_option(!(finest_level < 0 || finest_level >= levels), prefix + "finest_level",
                 "must be in [0, levels), got " + std::to_string(finest_level));
    check_option(!(max_iterations < 1), prefix + "max_iterations", "must be >= 1");
    check_option(!(speculate_max_points < 0), prefix + "speculate_max_points", "must be >= 0");
    check_option(convergence_eps >= 0 && min_step >= 0, prefix + "convergence_eps/min_step",
                 "must be >= 0");
    check_option(initial_lambda >= 0, prefix + "initial_lambda", "must be >= 0");
    check_option(lambda_down > 1 && lambda_up > 1, prefix + "lambda_down/lambda_up", "must be > 1");
    check_option(max_lambda > initial_lambda, prefix + "max_lambda", "must be > initial_lambda");
    check_option(noise_sigma > 0 && huber_k > 0, prefix + "noise_sigma/huber_k", "must be > 0");
    check_option(
        weak_valid_share <= ok_valid_share && !(weak_valid_share < 0) && !(ok_valid_share > 1),
        prefix + "ok_valid_share/weak_valid_share", "need 0 <= weak <= ok <= 1");
    check_option(ok_rms > 0 && weak_rms >= ok_rms, prefix + "ok_rms/weak_rms",
                 "need 0 < ok <= weak");
    check_option(!(workgroup_size < 8 || (workgroup_size & (workgroup_size - 1)) != 0),
                 prefix + "workgroup_size",
                 "must be a power of two >= 8, got " + std::to_string(workgroup_size));
    check_option(!(points_per_invocation < 0), prefix + "points_per_invocation",
                 "must be >= 1, or 0 for the device's choice, got " +
                     std::to_string(points_per_invocation));
    check_option(depth_variance_weighting == "off" || depth_variance_weighting == "cross" ||
                     depth_variance_weighting == "all",
                 prefix + "depth_variance_weighting",
                 "expected off, cross or all, got '" + depth_variance_weighting + "'");
    check_option(reduction == "auto" || reduction == "subgroup" || reduction == "shared",
                 prefix + "reduction",
                 "expected auto, subgroup or shared, got '" + reduction + "'");
  }
};

// The residual kernel's points per invocation: `option` when it is >= 1, else 16 on a CPU
// device (device type "cpu", see vk::DeviceInfo::type) and 4 on any other.
inline int points_per_invocation_for(int option, const std::string& device_type) {
  return device_choice(option, device_type, 16, 4);
}

}  // namespace flexvo
