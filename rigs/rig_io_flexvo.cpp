// The project's own rig calibration format: its loader and the writer save_rig.
//
// The format (YAML: cameras with model, size, intrinsics, distortion, rig_from_cam) is described
// once, in rigs/README_rig_format.md.
//
// Tolerances: a rotation is accepted when max|R^T R - I| <= kRotationTolerance (1e-6) and det R
// > 0, a quaternion when |norm - 1| <= 1e-6; the last row of a 4x4 must be 0 0 0 1 within 1e-9.
// Accepted rotations are re-orthonormalised. Camera axes: x right, y down, z forward.
//
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "rigs/rig_io_internal.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace rig_io_detail {

Rig load_flexvo(const fs::path& path) {
  const YamlReader y(path.string());
  const YAML::Node root = y.parse(read_text(path));
  if (!root.IsMap()) y.fail("(top level)", "a map with a 'cameras' list", "something else");
  Rig rig;
  rig.rig_frame.clear();
  if (root["flexvo_rig"]) {
    const double version = y.number(root["flexvo_rig"], "flexvo_rig");
    if (version != 1) y.fail("flexvo_rig", "format version 1", num(version));
  }
  y.check_keys(root, "", {"flexvo_rig", "rig_frame", "cameras"});
  if (root["rig_frame"]) rig.rig_frame = y.text(root["rig_frame"], "rig_frame");
  const YAML::Node cams = y.require(root, "cameras", "(top level)", "a list of cameras");
  if (!cams.IsSequence() || cams.size() == 0)
    y.fail("cameras", "a non-empty list of cameras", cams.IsSequence() ? "an empty list" : "a map");
  for (size_t i = 0; i < cams.size(); ++i) {
    const YAML::Node c = cams[i];
    const std::string at = "cameras[" + std::to_string(i) + "]";
    CameraCalibration cal;
    if (c.IsMap())
      y.check_keys(c, at,
                   {"name", "model", "width", "height", "fx", "fy", "cx", "cy", "distortion",
                    "rig_from_cam"});
    cal.name = y.text(y.require(c, "name", at, "a camera name"), at + ".name");
    if (cal.name.empty()) y.fail(at + ".name", "a non-empty name", "an empty string");
    for (size_t j = 0; j < i; ++j)
      if (rig.cameras[j].name == cal.name)
        y.fail(at + ".name", "a name no other camera has",
               in_quotes(cal.name) + ", also the name of cameras[" + std::to_string(j) + "]");
    cal.model = parse_model(
        y, y.text(y.require(c, "model", at, "pinhole, radtan or equidistant"), at + ".model"),
        at + ".model");
    cal.width = y.positive_int(y.require(c, "width", at, "a positive integer"), at + ".width");
    cal.height = y.positive_int(y.require(c, "height", at, "a positive integer"), at + ".height");
    cal.fx = y.positive(y.require(c, "fx", at, "a positive number"), at + ".fx");
    cal.fy = y.positive(y.require(c, "fy", at, "a positive number"), at + ".fy");
    cal.cx = y.number(y.require(c, "cx", at, "a number"), at + ".cx");
    cal.cy = y.number(y.require(c, "cy", at, "a number"), at + ".cy");
    if (c["distortion"] || cal.model != CameraModel::kPinhole) {
      const YAML::Node d = y.require(c, "distortion", at, distortion_what(cal.model));
      cal.distortion =
          y.numbers(d, at + ".distortion", distortion_sizes(cal.model), distortion_what(cal.model));
    }
    const std::string pf = at + ".rig_from_cam";
    const YAML::Node p =
        y.require(c, "rig_from_cam", at, "a 4x4 matrix or {translation, quaternion}");
    if (p.IsMap()) {
      y.check_keys(p, pf, {"translation", "quaternion"});
      const std::vector<double> t = y.numbers(y.require(p, "translation", pf, "3 numbers"),
                                              pf + ".translation", {3}, "3 numbers");
      const std::vector<double> q =
          y.numbers(y.require(p, "quaternion", pf, "4 numbers [w, x, y, z]"), pf + ".quaternion",
                    {4}, "4 numbers [w, x, y, z]");
      const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
      if (std::abs(quat.norm() - 1.0) > 1e-6)
        y.fail(pf + ".quaternion", "a unit quaternion (|norm - 1| <= 1e-6)",
               "norm " + num(quat.norm()));
      cal.rig_from_cam = y.checked_pose(quat.normalized().toRotationMatrix(),
                                        Eigen::Vector3d(t[0], t[1], t[2]), pf);
    } else {
      cal.rig_from_cam = y.pose_from_matrix(y.matrix4(p, pf), pf);
    }
    rig.cameras.push_back(cal);
  }
  if (rig.rig_frame.empty()) rig.rig_frame = rig.cameras[0].name;
  finish(rig, path.string());
  return rig;
}

}  // namespace rig_io_detail

void save_rig(const Rig& rig, const fs::path& path) {
  rig.validate(path.string());
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::Comment("flexvo rig calibration (format: rigs/README_rig_format.md)");
  out << YAML::BeginMap;
  out << YAML::Key << "flexvo_rig" << YAML::Value << 1;
  out << YAML::Key << "rig_frame" << YAML::Value << rig.rig_frame;
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const CameraCalibration& c : rig.cameras) {
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << c.name;
    out << YAML::Key << "model" << YAML::Value << camera_model_name(c.model);
    out << YAML::Key << "width" << YAML::Value << c.width;
    out << YAML::Key << "height" << YAML::Value << c.height;
    out << YAML::Key << "fx" << YAML::Value << c.fx;
    out << YAML::Key << "fy" << YAML::Value << c.fy;
    out << YAML::Key << "cx" << YAML::Value << c.cx;
    out << YAML::Key << "cy" << YAML::Value << c.cy;
    out << YAML::Key << "distortion" << YAML::Value << YAML::Flow << c.distortion;
    out << YAML::Key << "rig_from_cam" << YAML::Value << YAML::BeginSeq;
    const Eigen::Matrix4d m = c.rig_from_cam.matrix();
    for (int r = 0; r < 4; ++r) {
      out << YAML::Flow << std::vector<double>{m(r, 0), m(r, 1), m(r, 2), m(r, 3)};
    }
    out << YAML::EndSeq;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  std::ofstream f(path);
  if (!f) throw Error(path.string() + ": cannot open for writing");
  f << out.c_str() << "\n";
  if (!f) throw Error(path.string() + ": write failed");
}

}  // namespace flexvo
