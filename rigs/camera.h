// Camera models as small value types (pinhole, radial-tangential, equidistant) with an optional
// projection Jacobian, and whole-image undistortion to a pinhole target through OpenCV remap.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <variant>

#include "rigs/rig.h"

namespace flexvo {

// All models: pixel (0,0) is the centre of the top-left pixel; camera axes x right, y down, z
// forward. project() returns false when the point has no image (behind the camera, or outside
// the model's domain) and then leaves *uv and *J unspecified. unproject() returns the ray
// through the pixel scaled to z = 1.
class PinholeCamera {
 public:
  PinholeCamera(double fx, double fy, double cx, double cy) : fx_(fx), fy_(fy), cx_(cx), cy_(cy) {}
  bool project(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const;
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv) const;
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }

 private:
  double fx_, fy_, cx_, cy_;
};

// OpenCV's radial-tangential model: with (x, y) = (X/Z, Y/Z), r^2 = x^2 + y^2,
// x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2), y' likewise with p1/p2
// swapped; u = fx x' + cx. Points with Z <= 0 do not project. unproject() inverts the
// distortion by Gauss-Newton (NaN when it does not converge, far outside the calibrated area).
class RadTanCamera {
 public:
  RadTanCamera(double fx, double fy, double cx, double cy, double k1, double k2, double p1,
               double p2, double k3 = 0.0)
      : pinhole_(fx, fy, cx, cy), k1_(k1), k2_(k2), p1_(p1), p2_(p2), k3_(k3) {}
  bool project(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const;
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv) const;
  const PinholeCamera& pinhole() const { return pinhole_; }

 private:
  // Distorts normalised coordinates; *D = d distorted / d normalised.
  Eigen::Vector2d distort(const Eigen::Vector2d& xy, Eigen::Matrix2d* D) const;
  PinholeCamera pinhole_;
  double k1_, k2_, p1_, p2_, k3_;
};

// Kannala-Brandt as OpenCV's fisheye module and Kalibr's "equidistant" define it: theta the
// angle between the ray and the optical axis, theta_d = theta (1 + k1 theta^2 + k2 theta^4 +
// k3 theta^6 + k4 theta^8), u = fx theta_d X / sqrt(X^2 + Y^2) + cx. Rays up to 180 degrees
// off-axis project; unproject() (z = 1 rays) returns NaN for pixels at or beyond 90 degrees.
class EquidistantCamera {
 public:
  EquidistantCamera(double fx, double fy, double cx, double cy, double k1, double k2, double k3,
                    double k4)
      : pinhole_(fx, fy, cx, cy), k_{k1, k2, k3, k4} {}
  bool project(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const;
  Eigen::Vector3d unproject(const Eigen::Vector2d& uv) const;
  const PinholeCamera& pinhole() const { return pinhole_; }

 private:
  PinholeCamera pinhole_;
  double k_[4];
};

using Camera = std::variant<PinholeCamera, RadTanCamera, EquidistantCamera>;

// The model a calibration describes (validated: call Rig::validate first for user input).
Camera make_camera(const CameraCalibration& calibration);
bool project(const Camera& camera, const Eigen::Vector3d& p, Eigen::Vector2d* uv,
             Eigen::Matrix<double, 2, 3>* J = nullptr);
Eigen::Vector3d unproject(const Camera& camera, const Eigen::Vector2d& uv);

struct UndistorterOptions {
  // Target size; 0 keeps the source's.
  int width = 0;
  int height = 0;
  // true (default): the target's focal lengths are the source's scaled by the smallest factor
  // s for which every target pixel samples inside the source image (no invalid border), and
  // its principal point centres the valid area. How: the source image border is unprojected
  // (every pixel along each edge) to the z = 1 plane; the rectangle between the innermost left,
  // right, top and bottom edge points is the largest axis-aligned area every source ray covers;
  // s makes the target span it, then the full map is checked and s grown by 0.5% until every
  // sample lies within [0, w-1] x [0, h-1]. false: the target keeps the source's fx fy cx cy
  // (borders may be invalid, filled with 0).
  bool no_invalid_border = true;
};

// Maps a distorted camera's images to a pinhole camera with the same centre and orientation.
// The remap maps are computed once, in the constructor; apply() is one cv::remap (bilinear).
class Undistorter {
 public:
  Undistorter(const CameraCalibration& calibration, const UndistorterOptions& options = {});
  // The pinhole target: model pinhole, no distortion, same name and rig_from_cam.
  CameraCalibration target() const { return target_; }
  // Throws flexvo::Error when the image's size is not the calibration's.
  cv::Mat apply(const cv::Mat& image) const;

 private:
  void build_maps(const Camera& source);
  CameraCalibration source_;
  CameraCalibration target_;
  cv::Mat map_x_, map_y_;
};

}  // namespace flexvo
