// Rig calibration I/O: format detection, load_rig (which hands each format to its loader in
// rigs/rig_io_<format>.cpp: flexvo YAML, Kalibr camchain, KITTI calib.txt, EuRoC sensor.yaml,
// Middlebury 2014 calib.txt) and what those loaders share. The writers save_rig and
// save_kitti_calib live with their formats.
//
// Auto-detection: several files are EuRoC; a file with "P0:".."P9:" rows is KITTI, one with
// "cam0=[" is Middlebury; YAML with a "cameras" list is flexvo, with "T_BS" or a "%YAML:1.0"
// line EuRoC, with cam0: {camera_model, intrinsics} Kalibr.
#include <fstream>
#include <regex>
#include <sstream>

#include "rigs/rig.h"
#include "rigs/rig_io_internal.h"
#include "runtime/error.h"
#include "runtime/excerpt.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace rig_io_detail {

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// Appended piece by piece: as an out-of-line function, "'" + std::string&& trips GCC 12's
// -Wrestrict false positive at -O3.
std::string in_quotes(const std::string& s) {
  std::string quoted = "'";
  quoted += printable_excerpt(s);
  quoted += "'";
  return quoted;
}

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

}  // namespace rig_io_detail

using rig_io_detail::read_text;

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
      return rig_io_detail::load_flexvo(paths[0]);
    case RigFormat::kKalibr:
      return rig_io_detail::load_kalibr(paths[0]);
    case RigFormat::kKitti:
      return rig_io_detail::load_kitti(paths[0]);
    case RigFormat::kEuroc:
      return rig_io_detail::load_euroc(paths);
    case RigFormat::kMiddlebury:
      return rig_io_detail::load_middlebury(paths[0]);
    case RigFormat::kAuto:
      break;
  }
  throw Error("rig: unknown format");
}

}  // namespace flexvo
