// Rig calibration loaders (flexvo YAML, Kalibr camchain, KITTI calib.txt, EuRoC sensor.yaml,
// Middlebury 2014 calib.txt), format detection, and the writers save_rig / save_kitti_calib.
//
// The project's own rig format (YAML; rigs/README_rig_format.md has the user-facing copy):
//
//   flexvo_rig: 1                 # format version; marks the file for auto-detection
//   rig_frame: cam0               # optional, default: the first camera's name
//   cameras:                      # one entry per camera, in camera order
//     - name: cam0                # unique, non-empty
//       model: pinhole            # pinhole | radtan | equidistant
//       width: 1226               # pixels, > 0
//       height: 370
//       fx: 707.0912              # pixels, > 0
//       fy: 707.0912
//       cx: 601.8873              # pixels; (0, 0) is the centre of the top-left pixel
//       cy: 183.1104
//       distortion: []            # pinhole: []  (the key may be omitted)
//                                 # radtan: [k1, k2, p1, p2] or [k1, k2, p1, p2, k3] (OpenCV)
//                                 # equidistant: [k1, k2, k3, k4] (OpenCV fisheye, Kalibr)
//       rig_from_cam: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]
//                                 # 4x4 row-major, flat (16 numbers) or nested (4 rows of 4);
//                                 # maps camera coordinates to rig coordinates; metres
//     - name: cam1
//       ...
//       rig_from_cam:             # alternative form
//         translation: [0.537, 0, 0]      # metres: the camera centre in the rig frame
//         quaternion: [1, 0, 0, 0]        # [w, x, y, z], Hamilton, unit norm
//
// Tolerances: a rotation is accepted when max|R^T R - I| <= kRotationTolerance (1e-6) and det R
// > 0, a quaternion when |norm - 1| <= 1e-6; the last row of a 4x4 must be 0 0 0 1 within 1e-9.
// Accepted rotations are re-orthonormalised. Camera axes: x right, y down, z forward.
//
// Other formats, and what the loader makes of them:
// - Kalibr camchain (cam0..camN maps): camera_model pinhole; distortion_model radtan,
//   equidistant or none; intrinsics [fu, fv, pu, pv]; resolution [w, h]; T_cn_cnm1 (4x4 nested,
//   cam_n_from_cam_{n-1}) chains the cameras; the rig frame is cam0.
// - KITTI odometry calib.txt: rows "P0:" .. "P3:" (12 numbers, 3x4 row-major, rectified
//   K [I | t]); intrinsics from K; camera k's centre is -K^-1 p4 (p4 the fourth column),
//   taken relative to P0's, so the baseline of P1 is -P1[0][3] / fx. Other rows (Tr:) are
//   ignored. calib.txt has no image size: it is read from the first image in image_<k>/ beside
//   the file, or, without images, estimated as 2 c + 1 from the principal point (KITTI's is
//   within a few percent of the image centre). Cameras are named cam0.. ; rig frame cam0.
// - EuRoC sensor.yaml, one file per camera (camera order = argument order): the leading
//   "%YAML:1.0" line (an OpenCV-ism strict parsers reject) is dropped; T_BS (rows, cols, data
//   16 row-major) is rig_from_cam with the rig frame "body"; intrinsics [fu, fv, cu, cv];
//   distortion_model radial-tangential or equidistant; resolution [w, h]. A camera is named
//   after its file's folder (mav0/cam1/sensor.yaml -> cam1).
// - Middlebury 2014 calib.txt: cam0=[f 0 cx; 0 f cy; 0 0 1], cam1=[...], doffs, baseline (mm),
//   width, height; cam1's centre is +baseline/1000 m along x of cam0 (the rig frame). Its cx
//   differs from cam0's by doffs, which the intrinsics carry as they are.
// Auto-detection: several files are EuRoC; a file with "P0:".."P9:" rows is KITTI, one with
// "cam0=[" is Middlebury; YAML with a "cameras" list is flexvo, with "T_BS" or a "%YAML:1.0"
// line EuRoC, with cam0: {camera_model, intrinsics} Kalibr.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include "rigs/rig.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// A file quoted in a message: printable, short.
std::string in_quotes(const std::string& s) { return "'" + printable_excerpt(s) + "'"; }

// Calibration files are small; a bigger file is not one (and is not parsed).
constexpr uintmax_t kMaxCalibrationBytes = 1 << 20;

std::string read_text(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string() + ": no such file");
  if (fs::is_directory(path, ec))
    throw Error(path.string() + ": expected a calibration file, found a directory");
  const uintmax_t bytes = fs::file_size(path, ec);
  if (!ec && bytes > kMaxCalibrationBytes)
    throw Error(path.string() + ": expected a calibration file of at most 1 MiB, found " +
                std::to_string(bytes) + " bytes");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open for reading");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Field-aware access to a YAML tree: every failure names the file and the field path.
class YamlReader {
 public:
  explicit YamlReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& expected,
                         const std::string& found) const {
    throw Error(file_ + ": " + field + ": expected " + expected + ", found " + found);
  }

  YAML::Node parse(const std::string& text) const {
    try {
      return YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw Error(file_ + ": line " + std::to_string(e.mark.line + 1) +
                  ": expected valid YAML, found a syntax error (" + e.msg + ")");
    }
  }

  YAML::Node require(const YAML::Node& map, const std::string& key, const std::string& field,
                     const std::string& expected) const {
    if (!map.IsMap()) fail(field, "a map containing '" + key + "'", describe(map));
    const YAML::Node n = map[key];
    if (!n.IsDefined() || n.IsNull()) fail(field + "." + key, expected, "nothing (missing key)");
    return n;
  }

  double number(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, "a number", describe(n));
    std::string s = n.Scalar();
    // YAML's own spellings of the special values, then strtod for everything else.
    std::string lower = s;
    std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
    double v;
    if (lower == ".nan") {
      v = std::nan("");
    } else if (lower == ".inf" || lower == "+.inf") {
      v = INFINITY;
    } else if (lower == "-.inf") {
      v = -INFINITY;
    } else {
      char* end = nullptr;
      v = std::strtod(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size()) fail(field, "a number", in_quotes(s));
    }
    if (!std::isfinite(v)) fail(field, "a finite number", s);
    return v;
  }

  double positive(const YAML::Node& n, const std::string& field) const {
    const double v = number(n, field);
    if (v <= 0.0) fail(field, "a positive number", num(v));
    return v;
  }

  int positive_int(const YAML::Node& n, const std::string& field) const {
    const double v = number(n, field);
    if (v <= 0.0 || v != std::floor(v) || v > 1e6)
      fail(field, "a positive integer", printable_excerpt(n.Scalar()));
    return static_cast<int>(v);
  }

  std::string text(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, "a string", describe(n));
    return n.Scalar();
  }

  // A flat list of numbers; sizes: accepted lengths (empty: any).
  std::vector<double> numbers(const YAML::Node& n, const std::string& field,
                              const std::vector<size_t>& sizes, const std::string& what) const {
    if (!n.IsSequence()) fail(field, what, describe(n));
    if (!sizes.empty() && std::find(sizes.begin(), sizes.end(), n.size()) == sizes.end())
      fail(field, what, std::to_string(n.size()) + " values");
    std::vector<double> out;
    for (size_t i = 0; i < n.size(); ++i)
      out.push_back(number(n[i], field + "[" + std::to_string(i) + "]"));
    return out;
  }

  // A 4x4 matrix given flat (16 row-major) or nested (4 rows of 4).
  Eigen::Matrix4d matrix4(const YAML::Node& n, const std::string& field) const {
    const std::string what = "a 4x4 matrix (16 numbers row-major, or 4 rows of 4)";
    if (!n.IsSequence()) fail(field, what, describe(n));
    std::vector<double> v;
    if (n.size() > 0 && n[0].IsSequence()) {
      if (n.size() != 4) fail(field, what, std::to_string(n.size()) + " rows");
      for (size_t r = 0; r < 4; ++r) {
        const std::string row = field + "[" + std::to_string(r) + "]";
        const std::vector<double> rv = numbers(n[r], row, {4}, "a row of 4 numbers");
        v.insert(v.end(), rv.begin(), rv.end());
      }
    } else {
      v = numbers(n, field, {16}, what);
    }
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
    return m;
  }

  Eigen::Isometry3d pose_from_matrix(const Eigen::Matrix4d& m, const std::string& field) const {
    const Eigen::RowVector4d last = m.row(3);
    if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
      std::ostringstream s;
      s << "[" << last << "]";
      fail(field, "a last row of 0 0 0 1", s.str());
    }
    return checked_pose(m.topLeftCorner<3, 3>(), m.topRightCorner<3, 1>(), field);
  }

  Eigen::Isometry3d checked_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                 const std::string& field) const {
    const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (err > kRotationTolerance || R.determinant() < 0.0)
      fail(field,
           "a rotation in the top-left 3x3 (max|R^T R - I| <= " + num(kRotationTolerance) +
               ", det +1)",
           "max|R^T R - I| = " + num(err) + ", det " + num(R.determinant()));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = t;
    return normalized(T);
  }

  // Every key of `map` is one of `known` and appears once (yaml-cpp keeps duplicates and
  // looks up the first, so a second value would be silently ignored).
  void check_keys(const YAML::Node& map, const std::string& field,
                  const std::vector<std::string>& known) const {
    std::set<std::string> seen;
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    for (const auto& kv : map) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
      const std::string at = (field.empty() ? "" : field + ".") + printable_excerpt(key);
      const std::string line = "line " + std::to_string(kv.first.Mark().line + 1);
      if (std::find(known.begin(), known.end(), key) == known.end())
        fail(at, "one of the keys " + list, "an unknown key at " + line);
      if (!seen.insert(key).second) fail(at, "one value", "a second one at " + line);
    }
  }

  const std::string& file() const { return file_; }

 private:
  static std::string describe(const YAML::Node& n) {
    if (!n.IsDefined() || n.IsNull()) return "nothing";
    if (n.IsScalar()) return in_quotes(n.Scalar());
    if (n.IsSequence()) return "a list";
    return "a map";
  }
  std::string file_;
};

CameraModel parse_model(const YamlReader& y, const std::string& name, const std::string& field) {
  if (name == "pinhole") return CameraModel::kPinhole;
  if (name == "radtan") return CameraModel::kRadTan;
  if (name == "equidistant") return CameraModel::kEquidistant;
  y.fail(field, "one of pinhole, radtan, equidistant", in_quotes(name));
}

std::vector<size_t> distortion_sizes(CameraModel model) {
  switch (model) {
    case CameraModel::kPinhole:
      return {0};
    case CameraModel::kRadTan:
      return {4, 5};
    case CameraModel::kEquidistant:
      return {4};
  }
  return {};
}

std::string distortion_what(CameraModel model) {
  switch (model) {
    case CameraModel::kPinhole:
      return "an empty list for model pinhole";
    case CameraModel::kRadTan:
      return "4 or 5 numbers (k1 k2 p1 p2 [k3]) for model radtan";
    case CameraModel::kEquidistant:
      return "4 numbers (k1 k2 k3 k4) for model equidistant";
  }
  return "";
}

void finish(Rig& rig, const std::string& source) {
  if (rig.rig_frame.empty() && !rig.cameras.empty()) rig.rig_frame = rig.cameras[0].name;
  rig.validate(source);
}

// ---- flexvo -------------------------------------------------------------------------------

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

// ---- Kalibr -------------------------------------------------------------------------------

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

// ---- KITTI --------------------------------------------------------------------------------

std::optional<cv::Size> first_image_size(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return std::nullopt;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".pgm") files.push_back(e.path());
  }
  if (files.empty()) return std::nullopt;
  std::sort(files.begin(), files.end());
  const cv::Mat img = cv::imread(files.front().string(), cv::IMREAD_UNCHANGED);
  if (img.empty()) return std::nullopt;
  return img.size();
}

Rig load_kitti(const fs::path& path) {
  const std::string file = path.string();
  std::istringstream in(read_text(path));
  std::map<int, std::vector<double>> rows;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (line.size() < 3 || line[0] != 'P' || line[2] != ':' || line[1] < '0' || line[1] > '9')
      continue;
    const int k = line[1] - '0';
    const std::string field = std::string("P") + line[1];
    std::istringstream values(line.substr(3));
    std::vector<double> v;
    std::string tok;
    while (values >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size())
        throw Error(file + ": " + field + ": expected 12 numbers, found '" + printable_excerpt(tok) + "'");
      if (!std::isfinite(d))
        throw Error(file + ": " + field + "[" + std::to_string(v.size()) +
                    "]: expected a finite number, found " + tok);
      v.push_back(d);
    }
    if (v.size() != 12)
      throw Error(file + ": " + field + ": expected 12 numbers (3x4 row-major), found " +
                  std::to_string(v.size()));
    if (rows.count(k)) throw Error(file + ": " + field + ": expected once, found twice");
    rows[k] = v;
  }
  if (!rows.count(0)) throw Error(file + ": P0: expected a row 'P0: <12 numbers>', found none");
  Rig rig;
  rig.rig_frame = "cam0";
  Eigen::Vector3d centre0 = Eigen::Vector3d::Zero();
  for (int k = 0; rows.count(k); ++k) {
    const std::vector<double>& v = rows[k];
    const std::string field = "P" + std::to_string(k);
    Eigen::Matrix<double, 3, 4> P;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) P(r, c) = v[4 * r + c];
    const Eigen::Matrix3d K = P.leftCols<3>();
    if (K(0, 0) <= 0 || K(1, 1) <= 0)
      throw Error(file + ": " + field +
                  ": expected positive focal lengths P[0][0], P[1][1], found " + num(K(0, 0)) +
                  ", " + num(K(1, 1)));
    const double tol = 1e-9 * K(0, 0);
    if (std::abs(K(0, 1)) > tol || std::abs(K(1, 0)) > tol || std::abs(K(2, 0)) > 1e-9 ||
        std::abs(K(2, 1)) > 1e-9 || std::abs(K(2, 2) - 1.0) > 1e-9)
      throw Error(file + ": " + field +
                  ": expected a rectified projection K [I | t] (rows [fx 0 cx *; 0 fy cy *; 0 0 1 "
                  "*]), found another 3x4 matrix");
    CameraCalibration cal;
    cal.name = "cam" + std::to_string(k);
    cal.fx = K(0, 0);
    cal.fy = K(1, 1);
    cal.cx = K(0, 2);
    cal.cy = K(1, 2);
    const Eigen::Vector3d centre = -(K.inverse() * P.col(3));
    if (k == 0) centre0 = centre;
    for (int j = 0; j < k; ++j)
      if ((centre - centre0 - rig.cameras[j].rig_from_cam.translation()).norm() < 1e-9)
        throw Error(file + ": " + field + ": expected a camera displaced from P" +
                    std::to_string(j) + " (a non-zero baseline), found the same camera centre");
    cal.rig_from_cam.translation() = centre - centre0;
    const std::optional<cv::Size> size =
        first_image_size(path.parent_path() / ("image_" + std::to_string(k)));
    if (size) {
      cal.width = size->width;
      cal.height = size->height;
    } else {
      cal.width = static_cast<int>(std::lround(2.0 * cal.cx + 1.0));
      cal.height = static_cast<int>(std::lround(2.0 * cal.cy + 1.0));
    }
    rig.cameras.push_back(cal);
  }
  finish(rig, file);
  return rig;
}

// ---- EuRoC --------------------------------------------------------------------------------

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

// ---- Middlebury ---------------------------------------------------------------------------

Rig load_middlebury(const fs::path& path) {
  const std::string file = path.string();
  std::istringstream in(read_text(path));
  std::map<std::string, std::string> kv;
  std::string line;
  while (std::getline(in, line)) {
    const size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    key.erase(std::remove_if(key.begin(), key.end(), ::isspace), key.end());
    while (!value.empty() && std::isspace(static_cast<unsigned char>(value.back())))
      value.pop_back();
    kv[key] = value;
  }
  auto get = [&](const std::string& key, const std::string& expected) {
    const auto it = kv.find(key);
    if (it == kv.end())
      throw Error(file + ": " + key + ": expected " + expected + ", found nothing (missing key)");
    return it->second;
  };
  auto scalar = [&](const std::string& key, bool positive) {
    const std::string expected = positive ? "a positive number" : "a finite number";
    const std::string s = get(key, expected);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    const bool whole =
        !s.empty() && std::all_of(static_cast<const char*>(end), s.c_str() + s.size(), [](char ch) {
          return std::isspace(static_cast<unsigned char>(ch)) != 0;
        });
    if (!whole) throw Error(file + ": " + key + ": expected " + expected + ", found '" + printable_excerpt(s) + "'");
    if (!std::isfinite(v) || (positive && v <= 0))
      throw Error(file + ": " + key + ": expected " + expected + ", found " + s);
    return v;
  };
  auto matrix = [&](const std::string& key) {
    const std::string expected = "a 3x3 matrix [f 0 cx; 0 f cy; 0 0 1]";
    std::string s = get(key, expected);
    if (s.size() < 2 || s.front() != '[' || s.back() != ']')
      throw Error(file + ": " + key + ": expected " + expected + ", found '" + printable_excerpt(s) + "'");
    s = s.substr(1, s.size() - 2);
    std::replace(s.begin(), s.end(), ';', ' ');
    std::istringstream values(s);
    std::vector<double> v;
    std::string tok;
    while (values >> tok) {
      char* end = nullptr;
      const double d = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size() || !std::isfinite(d))
        throw Error(file + ": " + key + ": expected " + expected + ", found '" + tok + "' in it");
      v.push_back(d);
    }
    if (v.size() != 9)
      throw Error(file + ": " + key + ": expected " + expected + ", found " +
                  std::to_string(v.size()) + " numbers");
    if (v[0] <= 0 || v[4] <= 0)
      throw Error(file + ": " + key + ": expected positive focal lengths, found " + num(v[0]) +
                  ", " + num(v[4]));
    if (v[1] != 0 || v[3] != 0 || v[6] != 0 || v[7] != 0 || v[8] != 1)
      throw Error(file + ": " + key + ": expected " + expected + ", found another matrix");
    return v;
  };
  auto integer = [&](const std::string& key) {
    const double v = scalar(key, true);
    if (v != std::floor(v))
      throw Error(file + ": " + key + ": expected a positive integer, found " + num(v));
    return static_cast<int>(v);
  };
  Rig rig;
  rig.rig_frame = "cam0";
  const int width = integer("width"), height = integer("height");
  const double baseline_m = scalar("baseline", true) / 1000.0;
  scalar("doffs", false);  // required by the format; cx of the two cameras already carries it
  for (int k = 0; k < 2; ++k) {
    const std::vector<double> K = matrix("cam" + std::to_string(k));
    CameraCalibration cal;
    cal.name = "cam" + std::to_string(k);
    cal.width = width;
    cal.height = height;
    cal.fx = K[0];
    cal.fy = K[4];
    cal.cx = K[2];
    cal.cy = K[5];
    cal.rig_from_cam.translation() = Eigen::Vector3d(k * baseline_m, 0, 0);
    rig.cameras.push_back(cal);
  }
  finish(rig, file);
  return rig;
}

// ---- detection ----------------------------------------------------------------------------

}  // namespace

RigFormat detect_rig_format(const fs::path& path) {
  const std::string text = read_text(path);
  if (std::regex_search(text, std::regex("(^|\n)P[0-9]:"))) return RigFormat::kKitti;
  if (std::regex_search(text, std::regex("(^|\n)\\s*cam0\\s*=\\s*\\[")))
    return RigFormat::kMiddlebury;
  if (text.rfind("%YAML:1.0", 0) == 0 || std::regex_search(text, std::regex("(^|\n)T_BS\\s*:")))
    return RigFormat::kEuroc;
  if (std::regex_search(text, std::regex("(^|\n)(flexvo_rig|cameras)\\s*:")))
    return RigFormat::kFlexvo;
  if (std::regex_search(text, std::regex("(^|\n)cam0\\s*:"))) return RigFormat::kKalibr;
  throw Error(path.string() +
              ": expected a rig calibration (flexvo YAML, Kalibr camchain, KITTI calib.txt, "
              "EuRoC sensor.yaml or Middlebury calib.txt), found none of them; name one with "
              "--format");
}

Rig load_rig(const fs::path& path, RigFormat format) {
  return load_rig(std::vector<fs::path>{path}, format);
}

Rig load_rig(const std::vector<fs::path>& paths, RigFormat format) {
  if (paths.empty()) throw Error("rig: expected at least one calibration file, found none");
  if (format == RigFormat::kAuto) {
    if (paths.size() > 1) {
      format = RigFormat::kEuroc;
      for (const fs::path& p : paths)
        if (detect_rig_format(p) != RigFormat::kEuroc)
          throw Error(p.string() +
                      ": expected an EuRoC sensor.yaml (several files form one rig "
                      "only in that format), found another format");
    } else {
      format = detect_rig_format(paths[0]);
    }
  }
  if (format != RigFormat::kEuroc && paths.size() != 1)
    throw Error(paths[1].string() +
                ": expected one calibration file for this format (only "
                "EuRoC rigs are given as one file per camera), found " +
                std::to_string(paths.size()) + " files");
  switch (format) {
    case RigFormat::kFlexvo:
      return load_flexvo(paths[0]);
    case RigFormat::kKalibr:
      return load_kalibr(paths[0]);
    case RigFormat::kKitti:
      return load_kitti(paths[0]);
    case RigFormat::kEuroc:
      return load_euroc(paths);
    case RigFormat::kMiddlebury:
      return load_middlebury(paths[0]);
    case RigFormat::kAuto:
      break;
  }
  throw Error("rig: unknown format");
}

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

void save_kitti_calib(const Rig& rig, const fs::path& path) {
  rig.validate(path.string());
  const Eigen::Isometry3d& rig_from_cam0 = rig.cameras[0].rig_from_cam;
  std::ostringstream s;
  s << std::scientific << std::setprecision(12);
  for (int k = 0; k < rig.num_cameras(); ++k) {
    const CameraCalibration& c = rig.cameras[k];
    const std::string at = path.string() + ": cameras[" + std::to_string(k) + "]";
    if (c.model != CameraModel::kPinhole)
      throw Error(at + ".model: expected pinhole for a KITTI calib.txt, found " +
                  camera_model_name(c.model));
    const Eigen::Isometry3d cam0_from_cam = rig_from_cam0.inverse() * c.rig_from_cam;
    const Eigen::Vector3d t = cam0_from_cam.translation();
    if ((cam0_from_cam.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 ||
        std::abs(t.y()) > 1e-9 || std::abs(t.z()) > 1e-9)
      throw Error(at +
                  ".rig_from_cam: expected a camera parallel to camera 0 and displaced only "
                  "along x (KITTI's rectified layout), found another pose");
    s << "P" << k << ":";
    const double row[12] = {c.fx, 0, c.cx, -c.fx * t.x(), 0, c.fy, c.cy, 0, 0, 0, 1, 0};
    for (double v : row) s << " " << v;
    s << "\n";
  }
  std::ofstream f(path);
  if (!f) throw Error(path.string() + ": cannot open for writing");
  f << s.str();
  if (!f) throw Error(path.string() + ": write failed");
}

}  // namespace flexvo
