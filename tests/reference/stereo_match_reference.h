// The CPU reference of stereo_match.comp: the first-frame calibration's patch matcher in
// double precision (tests/reference/stereo_match_reference.cpp).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "vo/first_frame_calibration.h"

namespace flexvo::reference {

// Per cell (stereo_match_cell) of camera i the most textured pixel, its 7x7 patch searched by
// ZNCC in camera j in a band of +-12 px around the epipolar line of theta0; kept when distinct
// (best >= 0.9, the runner-up 0.02 below), sub-pixel by parabolas. In pair, then cell order.
std::vector<StereoMatch> match_static_pairs(const GpuFrame& frame, const RigModel& model,
                                            const std::vector<CameraPair>& pairs,
                                            const Eigen::VectorXd& theta0);

}  // namespace flexvo::reference
