// Options of semi-dense point selection and of the tracker (§3.2), every field with its
// documented default; validate() names the first bad field.
#pragma once

#include <string>

namespace flexvo {

struct PointSelectOptions {
  // Blocks (in pixels of the level being selected) over which the adaptive gradient threshold
  // is computed: threshold = max(min_gradient, median |grad| of the block + gradient_offset),
  // smoothed over the 3x3 neighbouring blocks (as DSO does), so weakly textured regions still
  // contribute their relatively strongest pixels.
  int block_size = 16;
  double gradient_offset = 7.0;  // intensity units per pixel, DSO's setting_minGradHistAdd
  double min_gradient = 4.0;     // absolute floor of |grad|, below it a pixel is never taken
  // A block whose pixels all fail the threshold still gives its strongest pixel if that one
  // has at least min_gradient (keeps some constraint in flat regions).
  bool keep_block_best = true;
  // A level-l inverse depth pools the valid level-(l-1) children; children whose inverse
  // depths differ by more than this fraction of the largest are a depth edge and give NaN.
  double max_depth_spread = 0.1;

  // Empty when fine, otherwise "field: what is wrong".
  std::string validate() const {
    if (block_size < 2) return "points.block_size: must be >= 2, got " + std::to_string(block_size);
    if (!(min_gradient >= 0)) return "points.min_gradient: must be >= 0";
    if (!(gradient_offset >= 0)) return "points.gradient_offset: must be >= 0";
    if (!(max_depth_spread > 0)) return "points.max_depth_spread: must be > 0";
    return {};
  }
};

struct TrackerOptions {
  PointSelectOptions points;
  // Which (keyframe camera, frame camera) pairs are tracked (f_t of eq. 4): a preset of
  // vo/camera_pairs.h (L2L, intra, all, each optionally +S) or a list like "0-0,0-1".
  std::string tracking_pairs = "all";
  // Pyramid levels used, coarse to fine: from min(levels, frame levels) - 1 down to
  // finest_level. 6 levels: a 1241x376 image is tracked from 39x12 up (5 levels, from 77x23,
  // did not converge on real KITTI 06 from a zero-motion guess at 1.2 m/frame; see
  // OdometryOptions::pyramid_levels for the numbers).
  int levels = 6;
  int finest_level = 0;
  // LM iterations per level (coarse levels are cheap; the fine ones matter for accuracy).
  int max_iterations = 30;
  // Level done when the relative decrease of the mean robust energy of an accepted step is
  // below this, or when the step is below min_step (metres / radians / brightness units).
  double convergence_eps = 1e-5;
  double min_step = 1e-7;
  // LM damping: (H + lambda diag(H)) delta = -g, lambda divided by lambda_down after an
  // accepted step and multiplied by lambda_up after a rejected one.
  double initial_lambda = 1e-4;
  double lambda_down = 4.0;
  double lambda_up = 8.0;
  double max_lambda = 1e8;
  // Robust weighting: Huber threshold = huber_k * noise_sigma (intensity units), noise_sigma
  // the expected photometric noise of one residual (sensor noise plus interpolation).
  double noise_sigma = 4.0;
  double huber_k = 1.5;
  // Affine brightness r = I_j - (a I_i + b), one (a, b) per enabled pair (so cameras with
  // different exposures stay independent; with L2L/intra that is one per frame camera).
  bool estimate_brightness = true;
  // Runs the rig model's post_step (stereo3's pan correction) after each tracked frame.
  bool apply_post_step = true;
  // Quality: status ok when valid_share >= ok_valid_share and residual_rms <= ok_rms, weak
  // when valid_share >= weak_valid_share (and residual_rms <= weak_rms), lost otherwise.
  // ok_valid_share 0.3 (was 0.5, the keyframe's min_valid_share): the share measures overlap
  // with the keyframe, which the keyframe decision acts on at 0.5; a sound track at 0.49 was
  // called weak (KITTI 06 every 2nd frame: 2 such frames, both then keyframes).
  double ok_valid_share = 0.3;
  double weak_valid_share = 0.2;
  // ok_rms = weak_rms: an absolute residual threshold is a property of the sensor (real KITTI
  // converges at 7-17, synthetic images at 5-8), so a wrong basin is told by the residual
  // relative to the recent frames' (OdometryOptions::suspect_rms_ratio); the absolute bound
  // only marks what no converged track gives (docs/decisions.md, "Wrong basins").
  double ok_rms = 20.0;    // intensity units
  double weak_rms = 20.0;  // intensity units
  // Workgroup size of the residual kernel (power of two) and points per invocation.
  int workgroup_size = 128;
  int points_per_invocation = 4;
  // Workgroup reduction: "auto" (subgroup where the device has subgroup arithmetic and the
  // workgroup has <= 256 invocations, else shared memory), "subgroup", "shared".
  std::string reduction = "auto";

  std::string validate() const {
    if (auto e = points.validate(); !e.empty()) return e;
    if (tracking_pairs.empty()) return "tracking_pairs: must not be empty";
    if (levels < 1) return "levels: must be >= 1, got " + std::to_string(levels);
    if (finest_level < 0 || finest_level >= levels)
      return "finest_level: must be in [0, levels), got " + std::to_string(finest_level);
    if (max_iterations < 1) return "max_iterations: must be >= 1";
    if (!(convergence_eps >= 0) || !(min_step >= 0))
      return "convergence_eps/min_step: must be >= 0";
    if (!(initial_lambda >= 0)) return "initial_lambda: must be >= 0";
    if (!(lambda_down > 1) || !(lambda_up > 1)) return "lambda_down/lambda_up: must be > 1";
    if (!(max_lambda > initial_lambda)) return "max_lambda: must be > initial_lambda";
    if (!(noise_sigma > 0) || !(huber_k > 0)) return "noise_sigma/huber_k: must be > 0";
    if (!(weak_valid_share <= ok_valid_share) || weak_valid_share < 0 || ok_valid_share > 1)
      return "ok_valid_share/weak_valid_share: need 0 <= weak <= ok <= 1";
    if (!(ok_rms > 0) || !(weak_rms >= ok_rms)) return "ok_rms/weak_rms: need 0 < ok <= weak";
    if (workgroup_size < 8 || (workgroup_size & (workgroup_size - 1)) != 0)
      return "workgroup_size: must be a power of two >= 8, got " + std::to_string(workgroup_size);
    if (points_per_invocation < 1) return "points_per_invocation: must be >= 1";
    if (reduction != "auto" && reduction != "subgroup" && reduction != "shared")
      return "reduction: expected auto, subgroup or shared, got '" + reduction + "'";
    return {};
  }
};

}  // namespace flexvo
