// Loader of EuRoC sensor.yaml calibrations (one file per camera).
//
// EuRoC sensor.yaml, one file per camera (camera order = argument order): the leading
// "%YAML:1.0" line (an OpenCV-ism strict parsers reject) is dropped; T_BS (rows, cols, data
// 16 row-major) is rig_from_cam with the rig frame "body"; intrinsics [fu, fv, cu, cv];
// distortion_model radial-tangential or equidistant; resolution [w, h]. A camera is named
// after its file's folder (mav0/cam1/sensor.yaml -> cam1).
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <string>

#include "rigs/rig_io_internal.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace rig_io_detail {

namespace {

CameraCalibration load_euroc_camera(const fs::path& path, int index) {
  const YamlReader y(path.string());
  std::string text = read_text(path);
  // Drop the "%YAML:1.0" directive OpenCV writes: yaml-cpp accepts only "%YAML 1.x".
  if (text.rfind("%YAML", 0) == 0) {
    const size_t eol = text.find('\n');
    text = eol == std::string::npos ? std::string() : text.substr(eol + 1);
  }
  const YAML::Node root = y.parse(text);
  if (!root.IsMap()) y.fail("(top level)", "a map of sensor fields", "something else");
  CameraCalibration cal;
  std::string folder = path.parent_path().filename().string();
  cal.name = folder.empty() || folder == "." ? "cam" + std::to_string(index) : folder;
  if (root["camera_model"]) {
    const std::string m = y.text(root["camera_model"], "camera_model");
    if (m != "pinhole") y.fail("camera_model", "pinhole", in_quotes(m));
  }
  const YAML::Node tbs = y.require(root, "T_BS", "(top level)", "a 4x4 matrix {rows, cols, data}");
  if (tbs.IsMap()) {
    const int rows = y.positive_int(y.require(tbs, "rows", "T_BS", "4"), "T_BS.rows");
    const int cols = y.positive_int(y.require(tbs, "cols", "T_BS", "4"), "T_BS.cols");
    if (rows != 4 || cols != 4)
      y.fail("T_BS", "rows: 4, cols: 4", std::to_string(rows) + "x" + std::to_string(cols));
    cal.rig_from_cam = y.pose_from_matrix(
        y.matrix4(y.require(tbs, "data", "T_BS", "16 numbers"), "T_BS.data"), "T_BS.data");
  } else {
    cal.rig_from_cam = y.pose_from_matrix(y.matrix4(tbs, "T_BS"), "T_BS");
  }
  const std::vector<double> k =
      y.numbers(y.require(root, "intrinsics", "(top level)", "[fu, fv, cu, cv]"), "intrinsics", {4},
                "4 numbers [fu, fv, cu, cv]");
  for (int j = 0; j < 2; ++j)
    if (k[j] <= 0)
      y.fail("intrinsics[" + std::to_string(j) + "]", "a positive focal length", num(k[j]));
  cal.fx = k[0];
  cal.fy = k[1];
  cal.cx = k[2];
  cal.cy = k[3];
  const std::vector<double> res =
      y.numbers(y.require(root, "resolution", "(top level)", "[width, height]"), "resolution", {2},
                "2 numbers [width, height]");
  for (int j = 0; j < 2; ++j)
    if (res[j] <= 0 || res[j] != std::floor(res[j]) || res[j] > 1e6)
      y.fail("resolution[" + std::to_string(j) + "]", "a positive integer up to 1000000",
             num(res[j]));
  cal.width = static_cast<int>(res[0]);
  cal.height = static_cast<int>(res[1]);
  const std::string dm = root["distortion_model"]
                             ? y.text(root["distortion_model"], "distortion_model")
                             : std::string("none");
  if (dm == "radial-tangential" || dm == "radtan") {
    cal.model = CameraModel::kRadTan;
  } else if (dm == "equidistant") {
    cal.model = CameraModel::kEquidistant;
  } else if (dm == "none") {
    cal.model = CameraModel::kPinhole;
  } else {
    y.fail("distortion_model", "one of radial-tangential, equidistant, none", in_quotes(dm));
  }
  if (cal.model != CameraModel::kPinhole)
    cal.distortion = y.numbers(
        y.require(root, "distortion_coefficients", "(top level)", distortion_what(cal.model)),
        "distortion_coefficients", distortion_sizes(cal.model), distortion_what(cal.model));
  return cal;
}

}  // namespace

Rig load_euroc(const std::vector<fs::path>& paths) {
  Rig rig;
  rig.rig_frame = "body";
  std::string source;
  for (size_t i = 0; i < paths.size(); ++i) {
    CameraCalibration cal = load_euroc_camera(paths[i], static_cast<int>(i));
    for (size_t j = 0; j < rig.cameras.size(); ++j)
      if (rig.cameras[j].name == cal.name)
        throw Error(paths[i].string() +
                    ": camera name (its folder): expected a name no other "
                    "camera has, found '" +
                    cal.name + "', also the name of " + paths[j].string());
    rig.cameras.push_back(cal);
    source += (i ? " + " : "") + paths[i].string();
  }
  finish(rig, source);
  return rig;
}

}  // namespace rig_io_detail

}  // namespace flexvo
