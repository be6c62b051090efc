// Feature start: see vo/feature_start.h.
#include "vo/feature_start.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <cmath>

namespace flexvo {
namespace {

// The median of the positive, finite inverse depths within +-2 px of (u, v); NaN with fewer
// than 3 (a corner sits on a gradient the semi-dense depth usually covers, or next to one).
float local_inverse_depth(const cv::Mat& idepth, int u, int v) {
  float vals[25];
  int n = 0;
  for (int y = std::max(0, v - 2); y <= std::min(idepth.rows - 1, v + 2); ++y)
    for (int x = std::max(0, u - 2); x <= std::min(idepth.cols - 1, u + 2); ++x) {
      const float d = idepth.at<float>(y, x);
      if (std::isfinite(d) && d > 0) vals[n++] = d;
    }
  if (n < 3) return NAN;
  std::nth_element(vals, vals + n / 2, vals + n);
  return vals[n / 2];
}

}  // namespace

FeatureKeyframe::FeatureKeyframe(const cv::Mat& image, const cv::Mat& inverse_depth,
                                 const CameraCalibration& cam, const FeatureStartOptions& options)
    : options_(options), camera_(cam.fx, cam.fy, cam.cx, cam.cy) {
  if (image.empty() || image.type() != CV_8UC1 || inverse_depth.type() != CV_32F ||
      inverse_depth.size() != image.size())
    return;
  auto orb = cv::ORB::create(options.max_features);
  std::vector<cv::KeyPoint> corners;
  cv::Mat desc;
  orb->detectAndCompute(image, cv::noArray(), corners, desc);
  for (size_t i = 0; i < corners.size(); ++i) {
    const cv::Point2f p = corners[i].pt;
    const float d = local_inverse_depth(inverse_depth, int(std::lround(p.x)), int(std::lround(p.y)));
    if (!std::isfinite(d)) continue;
    const Eigen::Vector3d ray = camera_.unproject(Eigen::Vector2d(p.x, p.y));
    points_.emplace_back(float(ray.x() / d), float(ray.y() / d), float(1.0 / d));
    descriptors_.push_back(desc.row(int(i)));
  }
}

FeatureStart FeatureKeyframe::locate(const cv::Mat& frame_image) const {
  FeatureStart out;
  if (points_.empty() || frame_image.empty() || frame_image.type() != CV_8UC1) return out;
  auto orb = cv::ORB::create(options_.max_features);
  std::vector<cv::KeyPoint> corners;
  cv::Mat desc;
  orb->detectAndCompute(frame_image, cv::noArray(), corners, desc);
  if (corners.empty()) return out;
  // Mutual best matches (Hamming distance) whose best is clearly better than the second best
  // (Lowe's ratio test).
  cv::BFMatcher matcher(cv::NORM_HAMMING, false);
  std::vector<std::vector<cv::DMatch>> forward, backward;
  matcher.knnMatch(descriptors_, desc, forward, 2);
  matcher.knnMatch(desc, descriptors_, backward, 1);
  std::vector<cv::DMatch> matches;
  for (const auto& f : forward) {
    if (f.empty()) continue;
    if (f.size() > 1 && f[0].distance > options_.max_ratio * f[1].distance) continue;
    const auto& b = backward[size_t(f[0].trainIdx)];
    if (b.empty() || b[0].trainIdx != f[0].queryIdx) continue;
    matches.push_back(f[0]);
  }
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;  // normalised coordinates
  for (const auto& m : matches) {
    const cv::Point2f p = corners[size_t(m.trainIdx)].pt;
    object.push_back(points_[size_t(m.queryIdx)]);
    const Eigen::Vector3d ray = camera_.unproject(Eigen::Vector2d(p.x, p.y));
    image.emplace_back(float(ray.x()), float(ray.y()));
  }
  out.matches = int(object.size());
  if (out.matches < options_.min_inliers) return out;
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  const bool solved = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, 300,
                                         float(options_.max_error_px / camera_.fx()), 0.999, inliers,
                                         cv::SOLVEPNP_EPNP);
  out.inliers = int(inliers.size());
  if (!solved || out.inliers < options_.min_inliers ||
      out.inliers < options_.min_inlier_share * out.matches)
    return out;
  // Refined on the inliers (Levenberg-Marquardt on the reprojection error).
  std::vector<cv::Point3f> obj_in;
  std::vector<cv::Point2f> img_in;
  for (int i : inliers) {
    obj_in.push_back(object[size_t(i)]);
    img_in.push_back(image[size_t(i)]);
  }
  cv::solvePnPRefineLM(obj_in, img_in, K, cv::noArray(), rvec, tvec);
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  for (int r = 0; r < 3; ++r) {
    te[r] = tvec.at<double>(r);
    for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
  }
  if (!Re.allFinite() || !te.allFinite()) return out;
  out.camf_from_camk.linear() = Re;
  out.camf_from_camk.translation() = te;
  out.ok = true;
  return out;
}

}  // namespace flexvo
