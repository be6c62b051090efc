// A wide-basin starting pose for the direct tracker (docs/decisions.md, "Feature start"):
// ORB corners of the keyframe's and the frame's image of one camera, matched by descriptor,
// lifted to 3-D with the keyframe's inverse depth, and a RANSAC PnP. Direct tracking converges
// only within a few pixels of coarse-level motion; a frame with no velocity to predict from
// (the first of a map) that already moves at speed, or one that every direct start lost, gets
// this start as well. On the host: it runs a few times per sequence.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <vector>

#include "rigs/camera.h"
#include "rigs/rig.h"

namespace flexvo {

struct FeatureStartOptions {
  int max_features = 2000;       // ORB corners per image
  double max_error_px = 4.0;     // RANSAC inlier bound on the reprojection error
  double max_ratio = 0.8;        // best match's distance to the second best's, at most
  int min_inliers = 30;          // fewer: no start
  double min_inlier_share = 0.1; // of the matches with depth; fewer: no start
};

struct FeatureStart {
  bool ok = false;
  Eigen::Isometry3d camf_from_camk = Eigen::Isometry3d::Identity();
  int matches = 0;  // descriptor matches whose keyframe corner has depth
  int inliers = 0;
};

// The keyframe side, computed once per keyframe.
class FeatureKeyframe {
 public:
  FeatureKeyframe() = default;
  // image: 8-bit grey; inverse_depth: CV_32F of the same size, NaN or <= 0 where unknown.
  FeatureKeyframe(const cv::Mat& image, const cv::Mat& inverse_depth, const CameraCalibration& cam,
                  const FeatureStartOptions& options);
  bool empty() const { return points_.empty(); }
  // The pose of the frame's camera relative to the keyframe's (same camera).
  FeatureStart locate(const cv::Mat& frame_image) const;

 private:
  FeatureStartOptions options_;
  PinholeCamera camera_{1, 1, 0, 0};  // the pipeline's (undistorted) camera
  std::vector<cv::Point3f> points_;  // keyframe camera coordinates of the corners with depth
  cv::Mat descriptors_;              // their ORB descriptors, one row each
};

}  // namespace flexvo
