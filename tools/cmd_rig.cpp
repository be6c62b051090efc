// `flexvo rig show` (cameras, intrinsics, distortion, distances between camera centres) and
// `flexvo rig convert` (any supported calibration -> the project's YAML or a KITTI calib.txt).
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rigs/rig.h"
#include "runtime/error.h"
#include "tools/commands.h"

namespace flexvo::cli {
namespace {

struct RigArgs {
  std::vector<std::string> files;
  std::string format = "auto";
  bool json = false;
  std::string out;
  std::string to = "flexvo";
};

Rig load(const RigArgs& a, RigFormat* used) {
  std::vector<std::filesystem::path> paths(a.files.begin(), a.files.end());
  RigFormat format = parse_rig_format(a.format);
  if (format == RigFormat::kAuto)
    format = paths.size() > 1 ? RigFormat::kEuroc : detect_rig_format(paths[0]);
  *used = format;
  return load_rig(paths, format);
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

void show(const RigArgs& a) {
  RigFormat format;
  const Rig rig = load(a, &format);
  const int n = rig.num_cameras();
  if (a.json) {
    nlohmann::json out;
    out["files"] = a.files;
    out["format"] = rig_format_name(format);
    out["rig_frame"] = rig.rig_frame;
    out["cameras"] = nlohmann::json::array();
    for (const CameraCalibration& c : rig.cameras) {
      const Eigen::Matrix4d m = c.rig_from_cam.matrix();
      nlohmann::json pose = nlohmann::json::array();
      for (int r = 0; r < 4; ++r) pose.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
      const Eigen::Vector3d t = c.rig_from_cam.translation();
      out["cameras"].push_back({{"name", c.name},
                                {"model", camera_model_name(c.model)},
                                {"width", c.width},
                                {"height", c.height},
                                {"fx", c.fx},
                                {"fy", c.fy},
                                {"cx", c.cx},
                                {"cy", c.cy},
                                {"distortion", c.distortion},
                                {"rig_from_cam", pose},
                                {"centre_m", {t.x(), t.y(), t.z()}}});
    }
    out["distances"] = nlohmann::json::array();
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        out["distances"].push_back({{"a", rig.cameras[i].name},
                                    {"b", rig.cameras[j].name},
                                    {"metres", (rig.cameras[i].rig_from_cam.translation() -
                                                rig.cameras[j].rig_from_cam.translation())
                                                   .norm()}});
    std::cout << out.dump(2) << "\n";
    return;
  }
  std::cout << "rig: " << n << " camera" << (n == 1 ? "" : "s") << ", format "
            << rig_format_name(format) << ", rig frame " << rig.rig_frame << "\n";
  for (const CameraCalibration& c : rig.cameras) {
    std::cout << "  " << c.name << ": " << camera_model_name(c.model) << " " << c.width << "x"
              << c.height << "  fx " << fmt("%.4f", c.fx) << " fy " << fmt("%.4f", c.fy) << " cx "
              << fmt("%.4f", c.cx) << " cy " << fmt("%.4f", c.cy) << "\n";
    std::cout << "    distortion:";
    if (c.distortion.empty()) std::cout << " none";
    for (double d : c.distortion) std::cout << " " << fmt("%.6g", d);
    const Eigen::Vector3d t = c.rig_from_cam.translation();
    std::cout << "\n    centre in rig frame: [" << fmt("%.4f", t.x()) << ", " << fmt("%.4f", t.y())
              << ", " << fmt("%.4f", t.z()) << "] m\n";
  }
  if (n > 1) std::cout << "distances between camera centres:\n";
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      std::cout << "  " << rig.cameras[i].name << " - " << rig.cameras[j].name << ": "
                << fmt("%.3f", (rig.cameras[i].rig_from_cam.translation() -
                                rig.cameras[j].rig_from_cam.translation())
                                   .norm())
                << " m\n";
}

void convert(const RigArgs& a) {
  RigFormat format;
  const Rig rig = load(a, &format);
  if (a.to == "flexvo") {
    save_rig(rig, a.out);
  } else if (a.to == "kitti") {
    save_kitti_calib(rig, a.out);
  } else {
    throw Error("--to: expected flexvo or kitti, found '" + a.to + "'");
  }
  std::cout << "wrote " << a.out << " (" << rig.num_cameras() << " cameras, from "
            << rig_format_name(format) << ")\n";
}

}  // namespace

void register_rig(CLI::App& app) {
  auto* rig = app.add_subcommand("rig", "Inspect and convert rig calibrations");
  rig->require_subcommand(1);
  auto args = std::make_shared<RigArgs>();
  const std::string formats = "auto|flexvo|kalibr|kitti|euroc|middlebury";
  const std::string files_help =
      "Calibration file(s); an EuRoC rig is one sensor.yaml per camera, in camera order";

  auto* show_cmd = rig->add_subcommand(
      "show", "Print every camera and the distance between every pair of camera centres");
  show_cmd->add_option("files", args->files, files_help)->required();
  show_cmd->add_option("--format", args->format, formats)->capture_default_str();
  show_cmd->add_flag("--json", args->json, "Print JSON");
  show_cmd->callback([args] { show(*args); });

  auto* convert_cmd =
      rig->add_subcommand("convert", "Convert a calibration to the flexvo YAML rig format");
  convert_cmd->add_option("files", args->files, files_help)->required();
  convert_cmd->add_option("--format", args->format, "Input format: " + formats)
      ->capture_default_str();
  convert_cmd->add_option("--out", args->out, "Output file")->required();
  convert_cmd->add_option("--to", args->to, "Output format: flexvo|kitti")->capture_default_str();
  convert_cmd->callback([args] { convert(*args); });
}

}  // namespace flexvo::cli
