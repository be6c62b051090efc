// Semi-dense point selection for tracking (as LSD-SLAM / DSO): pixels with a high gradient
// under an adaptive per-block threshold, with a valid inverse depth; plus the pooling of
// inverse depth maps down the pyramid.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "vo/track_options.h"

namespace flexvo {

struct SelectedPoint {
  float x = 0, y = 0;       // pixel of the level (integer positions)
  float inv_depth = 0;      // 1/z in 1/m, > 0
  float intensity = 0;      // keyframe intensity at the pixel
  float inv_depth_var = 0;  // variance of inv_depth (1/m^2); 0 when no variance was given
};

// Level l+1 inverse depth (floor(w/2) x floor(h/2), CV_32F, NaN = none) from level l: the mean
// of the valid 2x2 children, NaN when none is valid or they span a depth edge (spread above
// max_spread of the largest).
cv::Mat pool_inverse_depth(const cv::Mat& inv_depth, double max_spread);
// The same pooling with each pooled pixel's variance: the mean of its children's variances (a
// mean of neighbours, which regularisation has already made alike, is taken as no more certain
// than one of them). *var_out is NaN where *depth_out is.
void pool_inverse_depth(const cv::Mat& inv_depth, const cv::Mat& var, double max_spread,
                        cv::Mat* depth_out, cv::Mat* var_out);

// What the selection of one level image takes from its gradients alone: |grad| per pixel and
// the smoothed per-block threshold. A keyframe whose depth is selected from more than once (the
// pan settling's candidates) works it out once.
struct SelectionGrid {
  int width = 0, height = 0, blocks_x = 0, blocks_y = 0;
  std::vector<float> mag;          // |grad| per pixel
  std::vector<double> threshold;   // per block
};
SelectionGrid selection_grid(const float* gradient, int width, int height,
                             const PointSelectOptions& options);
// select_points with the grid of this level's gradients (selection_grid with the same options).
std::vector<SelectedPoint> select_points(const SelectionGrid& grid, const float* intensity,
                                         const cv::Mat& inv_depth,
                                         const PointSelectOptions& options,
                                         const cv::Mat& var = cv::Mat());

// Selects points of one level image. `intensity` is w*h floats, `gradient` w*h interleaved
// (gx, gy); `inv_depth` is w x h CV_32F (NaN = none). Pixels within 1 of the border are never
// taken (the tracker samples gradients there). Output in row-major pixel order (deterministic).
// `var` (w x h CV_32F, or empty: variance 0) gives each point's inv_depth_var.
std::vector<SelectedPoint> select_points(const float* intensity, const float* gradient, int width,
                                         int height, const cv::Mat& inv_depth,
                                         const PointSelectOptions& options,
                                         const cv::Mat& var = cv::Mat());

}  // namespace flexvo
