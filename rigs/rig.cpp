// Rig consistency checks and the names of camera models and calibration formats.
#include "rigs/rig.h"

#include <cmath>
#include <set>
#include <sstream>
#include <tuple>

#include "runtime/error.h"

namespace flexvo {

const char* camera_model_name(CameraModel model) {
  switch (model) {
    case CameraModel::kPinhole:
      return "pinhole";
    case CameraModel::kRadTan:
      return "radtan";
    case CameraModel::kEquidistant:
      return "equidistant";
  }
  return "unknown";
}

const char* rig_format_name(RigFormat format) {
  switch (format) {
    case RigFormat::kAuto:
      return "auto";
    case RigFormat::kFlexvo:
      return "flexvo";
    case RigFormat::kKalibr:
      return "kalibr";
    case RigFormat::kKitti:
      return "kitti";
    case RigFormat::kEuroc:
      return "euroc";
    case RigFormat::kMiddlebury:
      return "middlebury";
  }
  return "unknown";
}

RigFormat parse_rig_format(const std::string& name) {
  if (name == "auto") return RigFormat::kAuto;
  if (name == "flexvo") return RigFormat::kFlexvo;
  if (name == "kalibr") return RigFormat::kKalibr;
  if (name == "kitti") return RigFormat::kKitti;
  if (name == "euroc") return RigFormat::kEuroc;
  if (name == "middlebury") return RigFormat::kMiddlebury;
  throw Error(
      "rig format: expected one of auto, flexvo, kalibr, kitti, euroc, middlebury, found '" + name +
      "'");
}

namespace {

// Focal lengths outside this range are no camera (a 1e-300 px focal length turns every
// projection into inf).
constexpr double kMinFocalPx = 1;
constexpr double kMaxFocalPx = 1e6;

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

[[noreturn]] void fail(const std::string& source, const std::string& field,
                       const std::string& expected, const std::string& found) {
  throw Error(source + ": " + field + ": expected " + expected + ", found " + found);
}

}  // namespace

void Rig::validate(const std::string& source) const {
  if (cameras.empty()) fail(source, "cameras", "at least one camera", "none");
  if (rig_frame.empty()) fail(source, "rig_frame", "a name", "an empty string");
  std::set<std::string> names;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const CameraCalibration& c = cameras[i];
    const std::string at = "cameras[" + std::to_string(i) + "]";
    if (c.name.empty()) fail(source, at + ".name", "a non-empty name", "an empty string");
    if (!names.insert(c.name).second)
      fail(source, at + ".name", "a name no other camera has", "a second '" + c.name + "'");
    if (c.width <= 0) fail(source, at + ".width", "a positive integer", std::to_string(c.width));
    if (c.height <= 0) fail(source, at + ".height", "a positive integer", std::to_string(c.height));
    const std::pair<const char*, double> focal[] = {{"fx", c.fx}, {"fy", c.fy}};
    for (const auto& [field, v] : focal) {
      if (!std::isfinite(v) || v <= 0.0)
        fail(source, at + "." + field, "a positive number", num(v));
      if (v < kMinFocalPx || v > kMaxFocalPx)
        fail(source, at + "." + field,
             "a focal length in [" + num(kMinFocalPx) + ", " + num(kMaxFocalPx) + "] pixels",
             num(v));
    }
    const std::tuple<const char*, double, int> centre[] = {{"cx", c.cx, c.width},
                                                           {"cy", c.cy, c.height}};
    for (const auto& [field, v, size] : centre) {
      if (!std::isfinite(v)) fail(source, at + "." + field, "a finite number", num(v));
      if (v < -size || v > 2.0 * size)
        fail(source, at + "." + field,
             "a principal point within one image size of the image, [" + num(-size) + ", " +
                 num(2.0 * size) + "]",
             num(v));
    }
    const size_t nd = c.distortion.size();
    switch (c.model) {
      case CameraModel::kPinhole:
        if (nd != 0)
          fail(source, at + ".distortion", "no coefficients for model pinhole", std::to_string(nd));
        break;
      case CameraModel::kRadTan:
        if (nd != 4 && nd != 5)
          fail(source, at + ".distortion", "4 or 5 coefficients (k1 k2 p1 p2 [k3]) for radtan",
               std::to_string(nd));
        break;
      case CameraModel::kEquidistant:
        if (nd != 4)
          fail(source, at + ".distortion", "4 coefficients (k1 k2 k3 k4) for equidistant",
               std::to_string(nd));
        break;
    }
    for (size_t k = 0; k < nd; ++k)
      if (!std::isfinite(c.distortion[k]))
        fail(source, at + ".distortion[" + std::to_string(k) + "]", "a finite number",
             num(c.distortion[k]));
    for (size_t j = 0; j < i; ++j) {
      const Eigen::Isometry3d d = cameras[j].rig_from_cam.inverse() * c.rig_from_cam;
      if (d.translation().norm() < 1e-9 &&
          (d.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9)
        fail(source, at + ".rig_from_cam",
             "a pose other than cameras[" + std::to_string(j) + "]'s (the same pose is a zero "
             "baseline)",
             "the same pose");
    }
    const Eigen::Matrix4d m = c.rig_from_cam.matrix();
    if (!m.allFinite()) fail(source, at + ".rig_from_cam", "finite numbers", "NaN or inf");
    const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
    const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (err > kRotationTolerance || R.determinant() < 0.0)
      fail(source, at + ".rig_from_cam",
           "a rotation (|R^T R - I| <= " + num(kRotationTolerance) + ", det +1)",
           "|R^T R - I| = " + num(err) + ", det " + num(R.determinant()));
  }
}

}  // namespace flexvo
