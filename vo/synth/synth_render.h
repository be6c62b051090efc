// Pinhole rendering of a synthetic scene: intensity (4 rotated-grid samples per pixel) and
// ground-truth inverse depth (1/z of the pixel-centre ray, NaN where the ray hits nothing).
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "vo/synth/synth_scene.h"

namespace flexvo::synth {

struct PinholeView {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixel (0,0) is the centre of the top-left pixel
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
};

// intensity and inverse_depth become CV_32FC1 of the view's size. threads <= 0: all cores.
// The result does not depend on the number of threads.
void render_view(const Scene& scene, const PinholeView& view, cv::Mat& intensity,
                 cv::Mat& inverse_depth, int threads = 0);

}  // namespace flexvo::synth
