// What the calibration readers of rigs/rig_io*.cpp share (not installed): reading a file with a
// size limit, field-aware YAML access, camera model and distortion checks, one loader per format.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace flexvo::rig_io_detail {

// A number as messages print it (10 significant digits).
std::string num(double v);
// A file quoted in a message: printable, short.
std::string in_quotes(const std::string& s);
// Calibration files are small; a bigger file is not one (and is not parsed).
constexpr uintmax_t kMaxCalibrationBytes = 1 << 20;
// The whole file; throws flexvo::Error naming it when it is missing, a folder, too big or
// unreadable.
std::string read_text(const std::filesystem::path& path);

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

CameraModel parse_model(const YamlReader& y, const std::string& name, const std::string& field);
// Accepted distortion lengths of a model, and their description for messages.
std::vector<size_t> distortion_sizes(CameraModel model);
std::string distortion_what(CameraModel model);
// Names the rig frame after the first camera when the file did not, then validates the rig.
void finish(Rig& rig, const std::string& source);

// One loader per format, in rigs/rig_io_<format>.cpp.
Rig load_flexvo(const std::filesystem::path& path);
Rig load_kalibr(const std::filesystem::path& path);
Rig load_kitti(const std::filesystem::path& path);
Rig load_euroc(const std::vector<std::filesystem::path>& paths);
Rig load_middlebury(const std::filesystem::path& path);

}  // namespace flexvo::rig_io_detail
