// Rig calibration: cameras (name, model, resolution, intrinsics, distortion) and rig_from_cam.
// The rig frame is the reference camera's frame unless the calibration names another
// (EuRoC: the body/IMU frame).
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

namespace flexvo {

// Loaders and Rig::validate accept a rotation R when max|R^T R - I| <= kRotationTolerance and
// det R > 0 (calibration files print 9-12 digits; 1e-6 admits their rounding, not a wrong
// matrix). Accepted rotations are re-orthonormalised on load.
constexpr double kRotationTolerance = 1e-6;

enum class CameraModel { kPinhole, kRadTan, kEquidistant };

// "pinhole", "radtan", "equidistant"
const char* camera_model_name(CameraModel model);

struct CameraCalibration {
  std::string name;
  CameraModel model = CameraModel::kPinhole;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixel (0,0) is the centre of the top-left pixel
  // radtan: k1 k2 p1 p2 [k3]; equidistant: k1 k2 k3 k4; pinhole: empty.
  std::vector<double> distortion;
  Eigen::Isometry3d rig_from_cam = Eigen::Isometry3d::Identity();
};

struct Rig {
  std::string rig_frame = "cam0";  // name of the rig frame (a camera name, or e.g. "body")
  std::vector<CameraCalibration> cameras;

  int num_cameras() const { return static_cast<int>(cameras.size()); }
  Eigen::Isometry3d cam_from_rig(int cam) const { return cameras[cam].rig_from_cam.inverse(); }
  // Throws flexvo::Error naming `source` and the field when the rig is inconsistent.
  void validate(const std::string& source) const;
};

enum class RigFormat { kAuto, kFlexvo, kKalibr, kKitti, kEuroc, kMiddlebury };

// "auto", "flexvo", "kalibr", "kitti", "euroc", "middlebury"; throws on unknown names.
RigFormat parse_rig_format(const std::string& name);

// The name parse_rig_format accepts for a format.
const char* rig_format_name(RigFormat format);
// The format of a calibration file judged from its contents (see rigs/rig_io.cpp); throws
// flexvo::Error naming the file when it is none of the known ones or cannot be read.
RigFormat detect_rig_format(const std::filesystem::path& path);

// Loads a calibration. EuRoC rigs are given as several sensor.yaml files (one per camera, in
// camera order); every other format is a single file.
Rig load_rig(const std::filesystem::path& path, RigFormat format = RigFormat::kAuto);
Rig load_rig(const std::vector<std::filesystem::path>& paths, RigFormat format = RigFormat::kAuto);

// Writes the project's own YAML rig format.
void save_rig(const Rig& rig, const std::filesystem::path& path);
// Writes a KITTI odometry calib.txt (P0..Pk); only for parallel pinhole cameras displaced along
// the rig's x axis, as KITTI's are. Throws otherwise.
void save_kitti_calib(const Rig& rig, const std::filesystem::path& path);

}  // namespace flexvo
