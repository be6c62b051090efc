// Loader of Kalibr camchain calibrations.
//
// Kalibr camchain (cam0..camN maps): camera_model pinhole; distortion_model radtan,
// equidistant or none; intrinsics [fu, fv, pu, pv]; resolution [w, h]; T_cn_cnm1 (4x4 nested,
// cam_n_from_cam_{n-1}) chains the cameras; the rig frame is cam0.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <regex>
#include <string>

#include "rigs/rig_io_internal.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace rig_io_detail {

Rig load_kalibr(const fs::path& path) {
  const YamlReader y(path.string());
  const YAML::Node root = y.parse(read_text(path));
  if (!root.IsMap() || !root["cam0"]) y.fail("cam0", "a camera entry", "nothing (missing key)");
  Rig rig;
  rig.rig_frame = "cam0";
  Eigen::Isometry3d rig_from_prev = Eigen::Isometry3d::Identity();
  for (int i = 0; root["cam" + std::to_string(i)]; ++i) {
    const std::string at = "cam" + std::to_string(i);
    const YAML::Node c = root[at];
    CameraCalibration cal;
    cal.name = at;
    const std::string model =
        y.text(y.require(c, "camera_model", at, "pinhole"), at + ".camera_model");
    if (model != "pinhole") y.fail(at + ".camera_model", "pinhole", in_quotes(model));
    const std::vector<double> k = y.numbers(y.require(c, "intrinsics", at, "[fu, fv, pu, pv]"),
                                            at + ".intrinsics", {4}, "4 numbers [fu, fv, pu, pv]");
    cal.fx = k[0];
    cal.fy = k[1];
    cal.cx = k[2];
    cal.cy = k[3];
    for (int j = 0; j < 2; ++j)
      if (k[j] <= 0)
        y.fail(at + ".intrinsics[" + std::to_string(j) + "]", "a positive focal length", num(k[j]));
    const std::vector<double> res = y.numbers(y.require(c, "resolution", at, "[width, height]"),
                                              at + ".resolution", {2}, "2 numbers [width, height]");
    for (int j = 0; j < 2; ++j)
      if (res[j] <= 0 || res[j] != std::floor(res[j]) || res[j] > 1e6)
        y.fail(at + ".resolution[" + std::to_string(j) + "]", "a positive integer up to 1000000",
               num(res[j]));
    cal.width = static_cast<int>(res[0]);
    cal.height = static_cast<int>(res[1]);
    const std::string dm = c["distortion_model"]
                               ? y.text(c["distortion_model"], at + ".distortion_model")
                               : std::string("none");
    if (dm == "radtan") {
      cal.model = CameraModel::kRadTan;
    } else if (dm == "equidistant") {
      cal.model = CameraModel::kEquidistant;
    } else if (dm == "none") {
      cal.model = CameraModel::kPinhole;
    } else {
      y.fail(at + ".distortion_model", "one of radtan, equidistant, none", in_quotes(dm));
    }
    if (cal.model != CameraModel::kPinhole)
      cal.distortion = y.numbers(y.require(c, "distortion_coeffs", at, distortion_what(cal.model)),
                                 at + ".distortion_coeffs", distortion_sizes(cal.model),
                                 distortion_what(cal.model));
    if (i > 0) {
      const std::string tf = at + ".T_cn_cnm1";
      const Eigen::Isometry3d cn_from_prev =
          y.pose_from_matrix(y.matrix4(y.require(c, "T_cn_cnm1", at, "a 4x4 matrix"), tf), tf);
      rig_from_prev = rig_from_prev * cn_from_prev.inverse();
    }
    cal.rig_from_cam = rig_from_prev;
    rig.cameras.push_back(cal);
  }
  // cam0, cam2 without cam1: the chain T_cn_cnm1 has a hole.
  const std::regex cam_key("cam([0-9]+)");
  for (const auto& kv : root) {
    std::smatch m;
    const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string();
    if (std::regex_match(key, m, cam_key) && m[1].length() < 6 &&
        std::stoi(m[1]) >= rig.num_cameras())
      y.fail("cam" + std::to_string(rig.num_cameras()),
             "a camera entry (cameras are cam0..camN in order, and the file has " + key + ")",
             "nothing (missing key)");
  }
  finish(rig, path.string());
  return rig;
}

}  // namespace rig_io_detail

}  // namespace flexvo
