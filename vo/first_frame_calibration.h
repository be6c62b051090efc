// First-frame calibration (calibrate_first_frame): the rig parameters of the first frame from
// its static pairs' epipolar geometry, before the first static stereo (docs/DESIGN.md, "Data
// flow of one frame", step 5).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rigs/rig_model.h"
#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"
#include "stereo_match_layouts.h"
#include "vo/camera_pairs.h"
#include "vo/frame.h"

namespace flexvo {

// One textured patch of camera i matched in camera j.
struct StereoMatch {
  int i = 0, j = 0;
  Eigen::Vector3d xi, xj;  // normalised image coordinates (z = 1)
};

// The matcher's cell in px for a camera of width x height: STEREO_MATCH_CELL (16), halved
// (down to 4) while the camera has fewer than 128 cells. At 128x128 16-px cells gave 64 cells
// and 25 matches over a stereo pair, below the fit's 30 (docs/decisions.md, "First-frame
// calibration"). And the cells along a side of `size` px: the host loop
// `for (c = R + 1; c + cell < size - R - 1; c += cell)`.
int stereo_match_cell(int width, int height);
int stereo_match_cells(int size, int cell);

// Rig parameters of the first frame from its own stereo geometry. The keyframe's static stereo
// searches along epipolar lines of the current rig estimate; at the first frame that estimate
// is the calibration at rest, but a flexible rig may already be bent there (docs/decisions.md,
// "First-frame calibration"). So: match textured patches of each static pair by ZNCC in a band
// around the rest epipolar line, then fit theta to the matches' epipolar distance
// (Gauss-Newton, Huber, weak prior towards theta0; pan kept at theta0, static stereo cannot
// see it). No parameters, or fewer than 30 matches: theta0.
//
// In two halves (the odometry keeps the matches: its pan settling fits again to them,
// docs/decisions.md "Initial pan"). The matcher (shaders/stereo_match.comp, one invocation per
// cell; CPU reference tests/reference/stereo_match_reference.h): per cell of camera i
// (stereo_match_cell: 16 px but on small images) the most textured pixel, its 7x7 patch
// searched by ZNCC in camera j in a band of +-12 px around the
// epipolar line of theta0 and from -2 to max(8, width / 3) px along it; kept when distinct
// (best >= 0.9, the runner-up 0.02 below), sub-pixel by parabolas. Matches in pair, then cell
// order; `cells`, when given, receives every cell's record (valid or not) in that order.
class StaticPairMatcher {
 public:
  explicit StaticPairMatcher(vk::Context& ctx);
  std::vector<StereoMatch> match(const GpuFrame& frame, const RigModel& model,
                                 const std::vector<CameraPair>& pairs,
                                 const Eigen::VectorXd& theta0,
                                 std::vector<gpu::StereoMatchCell>* cells = nullptr);

 private:
  vk::Context& ctx_;
  vk::Kernel kernel_;
  vk::Stream stream_;
  vk::Buffer out_;
};
// The fit: theta minimising the matches' epipolar distance in pixels (fx[c]: camera c's focal
// length), Huber-weighted, with a weak prior towards theta0, and every pan parameter and the
// model's pan direction (RigModel::pan_direction) kept at theta0. Fewer than 30 matches, no
// parameters, or a fit that is not finite: theta0.
Eigen::VectorXd fit_static_params(const std::vector<StereoMatch>& matches, const RigModel& model,
                                  const std::vector<double>& fx, const Eigen::VectorXd& theta0);

}  // namespace flexvo
