// Camera models (pinhole, radial-tangential, equidistant) and whole-image undistortion.
#include "rigs/camera.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "runtime/error.h"

namespace flexvo {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Vector3d nan_ray() { return Eigen::Vector3d(kNaN, kNaN, kNaN); }

}  // namespace

bool PinholeCamera::project(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
                            Eigen::Matrix<double, 2, 3>* J) const {
  if (!(p.z() > 0.0)) return false;
  const double iz = 1.0 / p.z();
  *uv = Eigen::Vector2d(fx_ * p.x() * iz + cx_, fy_ * p.y() * iz + cy_);
  if (J) {
    *J << fx_ * iz, 0.0, -fx_ * p.x() * iz * iz, 0.0, fy_ * iz, -fy_ * p.y() * iz * iz;
  }
  return true;
}

Eigen::Vector3d PinholeCamera::unproject(const Eigen::Vector2d& uv) const {
  return Eigen::Vector3d((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_, 1.0);
}

Eigen::Vector2d RadTanCamera::distort(const Eigen::Vector2d& xy, Eigen::Matrix2d* D) const {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
  const Eigen::Vector2d out(x * radial + 2.0 * p1_ * x * y + p2_ * (r2 + 2.0 * x * x),
                            y * radial + p1_ * (r2 + 2.0 * y * y) + 2.0 * p2_ * x * y);
  if (D) {
    const double dr = k1_ + r2 * (2.0 * k2_ + 3.0 * k3_ * r2);  // d radial / d r2
    (*D)(0, 0) = radial + 2.0 * dr * x * x + 2.0 * p1_ * y + 6.0 * p2_ * x;
    (*D)(0, 1) = 2.0 * dr * x * y + 2.0 * p1_ * x + 2.0 * p2_ * y;
    (*D)(1, 0) = 2.0 * dr * x * y + 2.0 * p1_ * x + 2.0 * p2_ * y;
    (*D)(1, 1) = radial + 2.0 * dr * y * y + 6.0 * p1_ * y + 2.0 * p2_ * x;
  }
  return out;
}

bool RadTanCamera::project(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
                           Eigen::Matrix<double, 2, 3>* J) const {
  if (!(p.z() > 0.0)) return false;
  const double iz = 1.0 / p.z();
  const Eigen::Vector2d xy(p.x() * iz, p.y() * iz);
  Eigen::Matrix2d D;
  const Eigen::Vector2d d = distort(xy, J ? &D : nullptr);
  const PinholeCamera& k = pinhole_;
  *uv = Eigen::Vector2d(k.fx() * d.x() + k.cx(), k.fy() * d.y() + k.cy());
  if (J) {
    Eigen::Matrix<double, 2, 3> dxy;  // d (x, y) / d p
    dxy << iz, 0.0, -xy.x() * iz, 0.0, iz, -xy.y() * iz;
    *J = Eigen::DiagonalMatrix<double, 2>(k.fx(), k.fy()) * D * dxy;
  }
  return true;
}

Eigen::Vector3d RadTanCamera::unproject(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d target = pinhole_.unproject(uv).head<2>();
  Eigen::Vector2d xy = target;
  for (int it = 0; it < 50; ++it) {
    Eigen::Matrix2d D;
    const Eigen::Vector2d r = distort(xy, &D) - target;
    if (r.squaredNorm() < 1e-28) break;
    xy -= D.inverse() * r;
    if (!xy.allFinite()) return nan_ray();
  }
  if ((distort(xy, nullptr) - target).norm() > 1e-10) return nan_ray();
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0);
}

bool EquidistantCamera::project(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
                                Eigen::Matrix<double, 2, 3>* J) const {
  const double x = p.x(), y = p.y(), z = p.z();
  const double rho2 = x * x + y * y;
  const double rho = std::sqrt(rho2);
  const PinholeCamera& k = pinhole_;
  if (rho < 1e-12 * std::abs(z)) {
    // On the axis theta_d / rho -> 1 / z: the model is the pinhole there.
    return k.project(p, uv, J);
  }
  const double theta = std::atan2(rho, z);
  const double t2 = theta * theta;
  const double poly = 1.0 + t2 * (k_[0] + t2 * (k_[1] + t2 * (k_[2] + t2 * k_[3])));
  const double theta_d = theta * poly;
  const double s = theta_d / rho;
  *uv = Eigen::Vector2d(k.fx() * s * x + k.cx(), k.fy() * s * y + k.cy());
  if (J) {
    const double dtd =
        1.0 + t2 * (3.0 * k_[0] + t2 * (5.0 * k_[1] + t2 * (7.0 * k_[2] + 9.0 * t2 * k_[3])));
    const double n2 = rho2 + z * z;
    // d theta / d (x, y, z)
    const Eigen::Vector3d dtheta(z * x / (rho * n2), z * y / (rho * n2), -rho / n2);
    // d s / d p = dtd * dtheta / rho - theta_d * d rho / rho^2, with d rho = (x, y, 0) / rho
    Eigen::Vector3d ds = dtd * dtheta / rho;
    ds.x() -= theta_d * x / (rho2 * rho);
    ds.y() -= theta_d * y / (rho2 * rho);
    Eigen::Matrix<double, 2, 3> dd;  // d (s x, s y) / d p
    dd.row(0) = x * ds.transpose();
    dd.row(1) = y * ds.transpose();
    dd(0, 0) += s;
    dd(1, 1) += s;
    *J = Eigen::DiagonalMatrix<double, 2>(k.fx(), k.fy()) * dd;
  }
  return true;
}

Eigen::Vector3d EquidistantCamera::unproject(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d d = pinhole_.unproject(uv).head<2>();
  const double theta_d = d.norm();
  if (theta_d < 1e-15) return Eigen::Vector3d(d.x(), d.y(), 1.0);
  // Newton on theta (1 + k1 theta^2 + ...) = theta_d.
  double theta = theta_d;
  for (int it = 0; it < 50; ++it) {
    const double t2 = theta * theta;
    const double f =
        theta * (1.0 + t2 * (k_[0] + t2 * (k_[1] + t2 * (k_[2] + t2 * k_[3])))) - theta_d;
    const double df =
        1.0 + t2 * (3.0 * k_[0] + t2 * (5.0 * k_[1] + t2 * (7.0 * k_[2] + 9.0 * t2 * k_[3])));
    if (std::abs(f) < 1e-15) break;
    theta -= f / df;
  }
  if (!(theta >= 0.0) || theta >= M_PI / 2) return nan_ray();
  const double scale = std::tan(theta) / theta_d;
  return Eigen::Vector3d(d.x() * scale, d.y() * scale, 1.0);
}

Camera make_camera(const CameraCalibration& c) {
  const auto& d = c.distortion;
  switch (c.model) {
    case CameraModel::kPinhole:
      return PinholeCamera(c.fx, c.fy, c.cx, c.cy);
    case CameraModel::kRadTan:
      if (d.size() != 4 && d.size() != 5)
        throw Error("camera " + c.name + ": distortion: expected 4 or 5 coefficients for radtan");
      return RadTanCamera(c.fx, c.fy, c.cx, c.cy, d[0], d[1], d[2], d[3], d.size() == 5 ? d[4] : 0);
    case CameraModel::kEquidistant:
      if (d.size() != 4)
        throw Error("camera " + c.name + ": distortion: expected 4 coefficients for equidistant");
      return EquidistantCamera(c.fx, c.fy, c.cx, c.cy, d[0], d[1], d[2], d[3]);
  }
  throw Error("camera " + c.name + ": unknown model");
}

bool project(const Camera& camera, const Eigen::Vector3d& p, Eigen::Vector2d* uv,
             Eigen::Matrix<double, 2, 3>* J) {
  return std::visit([&](const auto& c) { return c.project(p, uv, J); }, camera);
}

Eigen::Vector3d unproject(const Camera& camera, const Eigen::Vector2d& uv) {
  return std::visit([&](const auto& c) { return c.unproject(uv); }, camera);
}

Undistorter::Undistorter(const CameraCalibration& calibration, const UndistorterOptions& options)
    : source_(calibration), target_(calibration) {
  const Camera source = make_camera(calibration);
  target_.model = CameraModel::kPinhole;
  target_.distortion.clear();
  target_.width = options.width > 0 ? options.width : calibration.width;
  target_.height = options.height > 0 ? options.height : calibration.height;
  const double w = target_.width - 1.0, h = target_.height - 1.0;
  if (!options.no_invalid_border) {
    build_maps(source);
    return;
  }
  // Innermost points of the source border on the z = 1 plane.
  double x_min = -INFINITY, x_max = INFINITY, y_min = -INFINITY, y_max = INFINITY;
  const int sw = calibration.width, sh = calibration.height;
  auto ray = [&](double u, double v) {
    const Eigen::Vector3d r = unproject(source, Eigen::Vector2d(u, v));
    if (!r.allFinite())
      throw Error("camera " + calibration.name + ": the source border pixel (" + std::to_string(u) +
                  ", " + std::to_string(v) +
                  ") has no z = 1 ray: expected a field of view below 180 degrees");
    return r;
  };
  for (int v = 0; v < sh; ++v) {
    x_min = std::max(x_min, ray(0, v).x());
    x_max = std::min(x_max, ray(sw - 1, v).x());
  }
  for (int u = 0; u < sw; ++u) {
    y_min = std::max(y_min, ray(u, 0).y());
    y_max = std::min(y_max, ray(u, sh - 1).y());
  }
  if (!(x_max > x_min && y_max > y_min))
    throw Error("camera " + calibration.name + ": expected a usable undistorted area, found none");
  double s =
      std::max(w / ((x_max - x_min) * calibration.fx), h / ((y_max - y_min) * calibration.fy));
  for (int attempt = 0; attempt < 200; ++attempt, s *= 1.005) {
    target_.fx = s * calibration.fx;
    target_.fy = s * calibration.fy;
    target_.cx = 0.5 * w - target_.fx * 0.5 * (x_min + x_max);
    target_.cy = 0.5 * h - target_.fy * 0.5 * (y_min + y_max);
    build_maps(source);
    double lo_x, hi_x, lo_y, hi_y;
    cv::minMaxLoc(map_x_, &lo_x, &hi_x);
    cv::minMaxLoc(map_y_, &lo_y, &hi_y);
    // -1 marks target pixels whose ray does not project; then the border is invalid.
    const double eps = 1e-3;
    if (lo_x >= -eps && hi_x <= sw - 1 + eps && lo_y >= -eps && hi_y <= sh - 1 + eps) {
      // Clamp the float rounding at the edges so no sample weights the constant border.
      cv::min(cv::max(map_x_, 0.0), sw - 1.0, map_x_);
      cv::min(cv::max(map_y_, 0.0), sh - 1.0, map_y_);
      return;
    }
  }
  throw Error("camera " + calibration.name +
              ": expected target intrinsics without invalid border, found none after 200 tries");
}

void Undistorter::build_maps(const Camera& source) {
  map_x_.create(target_.height, target_.width, CV_32FC1);
  map_y_.create(target_.height, target_.width, CV_32FC1);
  const PinholeCamera pin(target_.fx, target_.fy, target_.cx, target_.cy);
  for (int v = 0; v < target_.height; ++v) {
    float* mx = map_x_.ptr<float>(v);
    float* my = map_y_.ptr<float>(v);
    for (int u = 0; u < target_.width; ++u) {
      Eigen::Vector2d uv;
      if (project(source, pin.unproject(Eigen::Vector2d(u, v)), &uv) && uv.allFinite()) {
        mx[u] = static_cast<float>(uv.x());
        my[u] = static_cast<float>(uv.y());
      } else {
        mx[u] = my[u] = -1.0f;
      }
    }
  }
}

cv::Mat Undistorter::apply(const cv::Mat& image) const {
  if (image.cols != source_.width || image.rows != source_.height)
    throw Error("camera " + source_.name + ": expected a " + std::to_string(source_.width) + "x" +
                std::to_string(source_.height) + " image, found " + std::to_string(image.cols) +
                "x" + std::to_string(image.rows));
  cv::Mat out;
  cv::remap(image, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
  return out;
}

}  // namespace flexvo
