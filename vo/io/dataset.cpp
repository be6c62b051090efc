// Dataset readers: KITTI odometry, the synthetic layout (KITTI plus ground truth), EuRoC ASL
// and Middlebury 2014. Every user-caused problem is a flexvo::Error naming the file.
#include "vo/io/dataset.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "runtime/error.h"
#include "runtime/excerpt.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace fs = std::filesystem;

namespace flexvo {
namespace {

constexpr double kDeg = 3.141592653589793 / 180;

std::string frame_file(size_t i, const char* ext) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06zu.%s", i, ext);
  return buf;
}

void require_dir(const fs::path& p, const std::string& what) {
  if (!fs::is_directory(p)) throw Error(p.string() + ": " + what + " folder not found");
}

void require_file(const fs::path& p, const std::string& what) {
  if (!fs::is_regular_file(p)) throw Error(p.string() + ": " + what + " not found");
}

std::function<void(const std::string&)> warner(const DatasetOptions& o) {
  if (o.warn) return o.warn;
  return [](const std::string& m) { std::cerr << "warning: " << m << "\n"; };
}

// A folder or file the system refuses to read (permissions, a symbolic link loop, an I/O
// error): the path and the reason, not the library's exception text.
[[noreturn]] void rethrow_filesystem_error(const fs::filesystem_error& e) {
  const std::string path = e.path1().empty() ? std::string("dataset") : e.path1().string();
  throw Error(path + ": cannot read: " + e.code().message());
}

// times.txt: one time in seconds per line, increasing.
std::vector<int64_t> read_times(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open timestamps file (missing or unreadable)");
  std::vector<int64_t> times;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const size_t b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    const size_t e = line.find_last_not_of(" \t\r");
    const std::string at = path.string() + ":" + std::to_string(n);
    const std::string text = line.substr(b, e - b + 1);
    const int64_t t = parse_seconds_ns(text, at);
    if (t < 0)
      throw Error(at + ": expected a time in seconds >= 0, found '" + printable_excerpt(text) + "'");
    if (!times.empty() && t <= times.back()) {
      throw Error(at + ": timestamp " + format_seconds(t) +
                  " s goes backwards or repeats (previous " + format_seconds(times.back()) +
                  " s; expected increasing times)");
    }
    times.push_back(t);
  }
  return times;
}

// NNNNNN.png files in a KITTI-style image folder.
size_t count_frame_images(const fs::path& dir) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    n += name.size() == 10 && name.ends_with(".png") &&
         name.find_first_not_of("0123456789") == 6;
  }
  return n;
}

std::string dir_name(const fs::path& file) { return file.parent_path().filename().string() + "/"; }

// Configuration-like files (dataset.yaml) are read whole; a bigger one is not one.
constexpr uintmax_t kMaxTextFileBytes = 1 << 20;

cv::Mat read_gray(const fs::path& path, const CameraCalibration& cam) {
  cv::Mat img = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (img.empty())
    throw Error(path.string() + ": cannot read image (missing, unreadable or not an image)");
  if (img.channels() == 3)
    cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4)
    cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256);
  if (img.type() != CV_8UC1)
    throw Error(path.string() + ": unsupported image type (expected 8-bit gray or colour)");
  if (img.cols != cam.width || img.rows != cam.height) {
    throw Error(path.string() + ": image is " + std::to_string(img.cols) + "x" +
                std::to_string(img.rows) + " but the calibration of " + cam.name + " says " +
                std::to_string(cam.width) + "x" + std::to_string(cam.height));
  }
  return img;
}

// Shared by every reader: bundles of image paths with timestamps, optional GT poses.
class ImageDataset : public Dataset {
 public:
  DatasetFormat format() const override { return format_; }
  const fs::path& root() const override { return root_; }
  const Rig& rig() const override { return rig_; }
  size_t size() const override { return times_.size(); }
  int64_t timestamp_ns(size_t i) const override { return times_.at(i); }
  FrameBundle frame(size_t i) const override {
    FrameBundle b;
    b.timestamp_ns = times_.at(i);
    b.index = static_cast<int>(i);
    for (int c = 0; c < rig_.num_cameras(); ++c)
      b.images.push_back(read_gray(files_.at(i)[c], rig_.cameras[c]));
    return b;
  }
  bool has_gt_poses() const override { return !gt_poses_.empty(); }
  Eigen::Isometry3d gt_world_from_rig(size_t i) const override {
    if (gt_poses_.empty()) return Dataset::gt_world_from_rig(i);
    return gt_poses_.at(i);
  }

 protected:
  void check_not_empty() const {
    if (times_.empty()) throw Error(root_.string() + ": empty sequence (no frames found)");
  }
  // Loads poses from `path` (KITTI: one per frame; TUM/EuRoC: interpolated at the bundles).
  void load_gt(const fs::path& path, const std::function<void(const std::string&)>& warn) {
    const auto traj = read_trajectory(path);
    std::ifstream probe(path);
    std::string first;
    while (std::getline(probe, first) && (first.empty() || first[0] == '#')) {
    }
    std::istringstream ls(first);
    int tokens = 0;
    for (std::string t; ls >> t;) ++tokens;
    if (tokens == 12 && first.find(',') == std::string::npos) {
      if (traj.size() != times_.size()) {
        throw Error(path.string() + ": has " + std::to_string(traj.size()) +
                    " poses, expected one per frame (" + std::to_string(times_.size()) + ")");
      }
      for (const auto& p : traj) gt_poses_.push_back(p.pose);
      return;
    }
    std::vector<Eigen::Isometry3d> poses;
    size_t missing = 0;
    for (int64_t t : times_) {
      Eigen::Isometry3d T;
      if (interpolate_pose(traj, t, 200'000'000, &T))
        poses.push_back(T);
      else
        ++missing;
    }
    if (missing > 0) {
      warn(path.string() + ": ground truth does not cover " + std::to_string(missing) + " of " +
           std::to_string(times_.size()) + " frames; ground-truth poses disabled");
      return;
    }
    gt_poses_ = std::move(poses);
  }

  DatasetFormat format_ = DatasetFormat::kKitti;
  fs::path root_;
  Rig rig_;
  std::vector<int64_t> times_;
  std::vector<std::vector<fs::path>> files_;  // [bundle][camera]
  std::vector<Eigen::Isometry3d> gt_poses_;
};

// KITTI odometry and the synthetic layout (which is KITTI plus ground truth).
class KittiDataset final : public ImageDataset {
 public:
  KittiDataset(const fs::path& root, bool synth, const DatasetOptions& options) {
    const auto warn = warner(options);
    root_ = root;
    format_ = synth ? DatasetFormat::kSynth : DatasetFormat::kKitti;
    require_dir(root, synth ? "synthetic dataset" : "KITTI dataset");
    if (synth) {
      require_file(root / "rig.yaml", "rig calibration");
      rig_ = load_rig(root / "rig.yaml", RigFormat::kFlexvo);
      read_synth_meta(root / "dataset.yaml");
    } else {
      require_file(root / "calib.txt", "KITTI calibration");
      rig_ = load_rig(root / "calib.txt", RigFormat::kKitti);
    }
    require_dir(root / "image_0", "camera 0 image");
    // Real KITTI calibrations list P0..P3 while a download may hold only image_0/1 (gray).
    int with_images = 0;
    while (with_images < rig_.num_cameras() &&
           fs::is_directory(root / ("image_" + std::to_string(with_images))))
      ++with_images;
    if (fs::is_directory(root / ("image_" + std::to_string(rig_.num_cameras())))) {
      throw Error(root.string() + ": mismatched camera counts: the calibration has " +
                  std::to_string(rig_.num_cameras()) + " cameras but image_" +
                  std::to_string(rig_.num_cameras()) + "/ exists");
    }
    if (with_images < rig_.num_cameras()) {
      if (synth) {
        throw Error((root / ("image_" + std::to_string(with_images))).string() +
                    ": image folder not found (rig.yaml has " + std::to_string(rig_.num_cameras()) +
                    " cameras)");
      }
      warn(root.string() + ": calibration has " + std::to_string(rig_.num_cameras()) +
           " cameras but only image_0..image_" + std::to_string(with_images - 1) +
           " exist; using the first " + std::to_string(with_images));
      rig_.cameras.resize(with_images);
    }
    times_ = read_times(root / "times.txt");
    check_not_empty();
    if (synth && meta_frames_ != static_cast<int>(times_.size())) {
      throw Error((root / "times.txt").string() + ": has " + std::to_string(times_.size()) +
                  " frames, dataset.yaml says " + std::to_string(meta_frames_));
    }
    if (synth && meta_cameras_ != rig_.num_cameras()) {
      throw Error((root / "rig.yaml").string() +
                  ": mismatched camera counts: " + std::to_string(rig_.num_cameras()) +
                  " cameras, dataset.yaml says " + std::to_string(meta_cameras_));
    }
    for (int c = 0; c < rig_.num_cameras(); ++c) {
      const fs::path dir = root / ("image_" + std::to_string(c));
      const size_t images = count_frame_images(dir);
      if (images > times_.size()) {
        throw Error((root / "times.txt").string() + ": has " + std::to_string(times_.size()) +
                    " timestamps but " + dir.string() + " has " + std::to_string(images) +
                    " images (expected one timestamp per image)");
      }
    }
    for (size_t i = 0; i < times_.size(); ++i) {
      std::vector<fs::path> bundle;
      for (int c = 0; c < rig_.num_cameras(); ++c) {
        fs::path p = root / ("image_" + std::to_string(c)) / frame_file(i, "png");
        if (!fs::exists(p)) {
          throw Error(p.string() + ": missing image (times.txt lists " +
                      std::to_string(times_.size()) + " frames, " + dir_name(p) + " has " +
                      std::to_string(count_frame_images(p.parent_path())) + " images)");
        }
        bundle.push_back(std::move(p));
      }
      files_.push_back(std::move(bundle));
    }
    if (!options.gt_poses.empty())
      load_gt(options.gt_poses, warn);
    else if (fs::exists(root / "poses.txt"))
      load_gt(root / "poses.txt", warn);
    if (synth) read_synth_gt(root);
  }

  bool has_gt_rig_params() const override { return !gt_params_.empty(); }
  std::string gt_rig_model() const override { return model_; }
  Eigen::VectorXd gt_rig_params(size_t i) const override {
    if (gt_params_.empty()) return Dataset::gt_rig_params(i);
    return gt_params_.at(i);
  }
  bool has_gt_cam_from_rig() const override { return !gt_cam_from_rig_.empty(); }
  Eigen::Isometry3d gt_cam_from_rig(size_t i, int cam) const override {
    if (gt_cam_from_rig_.empty()) return Dataset::gt_cam_from_rig(i, cam);
    return gt_cam_from_rig_.at(i * rig_.num_cameras() + cam);
  }
  bool has_gt_depth() const override { return has_depth_; }
  cv::Mat gt_inverse_depth(size_t i, int cam) const override {
    if (!has_depth_) return Dataset::gt_inverse_depth(i, cam);
    const fs::path p = root_ / ("depth_" + std::to_string(cam)) / frame_file(i, "pfm");
    cv::Mat d = read_pfm(p);
    const auto& c = rig_.cameras.at(cam);
    if (d.type() != CV_32FC1 || d.cols != c.width || d.rows != c.height) {
      throw Error(p.string() + ": depth map is " + std::to_string(d.cols) + "x" +
                  std::to_string(d.rows) + "x" + std::to_string(d.channels()) + ", expected " +
                  std::to_string(c.width) + "x" + std::to_string(c.height) + "x1");
    }
    return d;
  }

 private:
  void read_synth_meta(const fs::path& path) {
    require_file(path, "dataset description");
    const uintmax_t bytes = fs::file_size(path);
    if (bytes > kMaxTextFileBytes)
      throw Error(path.string() + ": expected a dataset description of at most 1 MiB, found " +
                  std::to_string(bytes) + " bytes");
    YAML::Node y;
    try {
      y = YAML::LoadFile(path.string());
      model_ = y["rig_model"].as<std::string>();
      meta_frames_ = y["frames"].as<int>();
      meta_cameras_ = y["cameras"].as<int>();
      has_depth_ = y["depth"] ? y["depth"].as<bool>() : true;
    } catch (const YAML::Exception& e) {
      throw Error(path.string() + ": expected rig_model, frames and cameras: " + e.what());
    }
  }

  void read_synth_gt(const fs::path& root) {
    const fs::path csv = root / "rig_params_gt.csv";
    std::ifstream in(csv);
    if (!in) throw Error(csv.string() + ": ground-truth rig parameters not found");
    std::string line;
    std::getline(in, line);
    const size_t columns = std::count(line.begin(), line.end(), ',');
    for (int n = 2; std::getline(in, line); ++n) {
      if (line.empty()) continue;
      std::stringstream ls(line);
      std::string tok;
      std::getline(ls, tok, ',');
      Eigen::VectorXd theta(static_cast<int>(columns));
      for (size_t k = 0; k < columns; ++k) {
        if (!std::getline(ls, tok, ',')) {
          throw Error(csv.string() + ":" + std::to_string(n) + ": expected " +
                      std::to_string(columns + 1) + " columns");
        }
        theta[static_cast<int>(k)] = std::stod(tok) * kDeg;
      }
      gt_params_.push_back(theta);
    }
    if (gt_params_.size() != times_.size()) {
      throw Error(csv.string() + ": has " + std::to_string(gt_params_.size()) + " rows, expected " +
                  std::to_string(times_.size()));
    }
    const auto cams = read_kitti_poses(root / "cam_from_rig_gt.txt");
    if (cams.size() != times_.size() * rig_.num_cameras()) {
      throw Error((root / "cam_from_rig_gt.txt").string() + ": has " + std::to_string(cams.size()) +
                  " poses, expected frames x cameras = " +
                  std::to_string(times_.size() * rig_.num_cameras()));
    }
    gt_cam_from_rig_ = cams;
  }

  std::string model_ = "rigid";
  int meta_frames_ = 0, meta_cameras_ = 0;
  bool has_depth_ = false;
  std::vector<Eigen::VectorXd> gt_params_;
  std::vector<Eigen::Isometry3d> gt_cam_from_rig_;
};

// EuRoC ASL: mav0/camK/{sensor.yaml,data.csv,data/}; bundles matched by timestamp.
class EurocDataset final : public ImageDataset {
 public:
  EurocDataset(const fs::path& root, const DatasetOptions& options) {
    const auto warn = warner(options);
    root_ = root;
    format_ = DatasetFormat::kEuroc;
    require_dir(root, "EuRoC dataset");
    const fs::path mav = fs::is_directory(root / "mav0") ? root / "mav0" : root;
    require_dir(mav / "cam0", "EuRoC camera 0");
    std::vector<fs::path> sensors;
    std::vector<std::vector<std::pair<int64_t, fs::path>>> lists;
    for (int c = 0; fs::is_directory(mav / ("cam" + std::to_string(c))); ++c) {
      const fs::path dir = mav / ("cam" + std::to_string(c));
      require_file(dir / "sensor.yaml", "EuRoC camera calibration");
      sensors.push_back(dir / "sensor.yaml");
      lists.push_back(read_csv(dir));
    }
    rig_ = load_rig(sensors, RigFormat::kEuroc);
    if (rig_.num_cameras() != static_cast<int>(lists.size())) {
      throw Error(mav.string() + ": mismatched camera counts: " + std::to_string(lists.size()) +
                  " camera folders, calibration gives " + std::to_string(rig_.num_cameras()));
    }
    // Bundles: every cam0 image with a partner within max_time_diff in every other camera.
    std::vector<size_t> cursor(lists.size(), 0);
    std::vector<size_t> used(lists.size(), 0);
    for (const auto& [t0, path0] : lists[0]) {
      std::vector<fs::path> bundle = {path0};
      for (size_t c = 1; c < lists.size(); ++c) {
        auto& l = lists[c];
        size_t& k = cursor[c];
        while (k < l.size() && l[k].first < t0 - options.max_time_diff_ns) ++k;
        if (k < l.size() && std::llabs(l[k].first - t0) <= options.max_time_diff_ns)
          bundle.push_back(l[k].second);
        else
          break;
      }
      if (bundle.size() != lists.size()) continue;
      for (size_t c = 0; c < lists.size(); ++c) {
        ++used[c];
        if (c > 0) ++cursor[c];
      }
      times_.push_back(t0);
      files_.push_back(std::move(bundle));
    }
    size_t dropped = 0;
    std::string per_cam;
    for (size_t c = 0; c < lists.size(); ++c) {
      dropped += lists[c].size() - used[c];
      per_cam += (c ? ", cam" : "cam") + std::to_string(c) + ": " +
                 std::to_string(lists[c].size() - used[c]);
    }
    if (dropped > 0) {
      warn(mav.string() + ": dropped " + std::to_string(dropped) +
           " images without a partner in every camera (" + per_cam + ")");
    }
    check_not_empty();
    for (const auto& bundle : files_)
      for (const auto& p : bundle)
        if (!fs::exists(p)) throw Error(p.string() + ": missing image (listed in data.csv)");
    if (!options.gt_poses.empty())
      load_gt(options.gt_poses, warn);
    else if (fs::exists(root / "groundtruth_tum.txt"))
      load_gt(root / "groundtruth_tum.txt", warn);
    else if (fs::exists(mav / "state_groundtruth_estimate0" / "data.csv"))
      load_gt(mav / "state_groundtruth_estimate0" / "data.csv", warn);
  }

 private:
  static std::vector<std::pair<int64_t, fs::path>> read_csv(const fs::path& dir) {
    const fs::path csv = dir / "data.csv";
    std::ifstream in(csv);
    if (!in) throw Error(csv.string() + ": cannot open image list (missing or unreadable)");
    std::vector<std::pair<int64_t, fs::path>> out;
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      const size_t comma = line.find(',');
      const std::string at = csv.string() + ":" + std::to_string(n);
      if (comma == std::string::npos)
        throw Error(at + ": expected 'timestamp_ns,filename', found '" + line + "'");
      char* end = nullptr;
      const std::string ts = line.substr(0, comma);
      const long long t = std::strtoll(ts.c_str(), &end, 10);
      if (end == ts.c_str() || *end != '\0')
        throw Error(at + ": expected a timestamp in ns, found '" + ts + "'");
      std::string name = line.substr(comma + 1);
      name.erase(0, name.find_first_not_of(' '));
      if (!out.empty() && t <= out.back().first) {
        throw Error(at + ": timestamp " + ts + " goes backwards or repeats (previous " +
                    std::to_string(out.back().first) + "; expected increasing timestamps)");
      }
      out.emplace_back(t, dir / "data" / name);
    }
    return out;
  }
};

// Middlebury 2014: im0.png, im1.png, calib.txt, optional disp0GT.pfm -> inverse depth of cam0.
class MiddleburyDataset final : public ImageDataset {
 public:
  MiddleburyDataset(const fs::path& root, const DatasetOptions&) {
    root_ = root;
    format_ = DatasetFormat::kMiddlebury;
    require_dir(root, "Middlebury dataset");
    require_file(root / "calib.txt", "Middlebury calibration");
    rig_ = load_rig(root / "calib.txt", RigFormat::kMiddlebury);
    if (rig_.num_cameras() != 2) {
      throw Error((root / "calib.txt").string() +
                  ": mismatched camera counts: expected 2 cameras, found " +
                  std::to_string(rig_.num_cameras()));
    }
    require_file(root / "im0.png", "left image");
    require_file(root / "im1.png", "right image");
    times_ = {0};
    files_ = {{root / "im0.png", root / "im1.png"}};
    std::ifstream in(root / "calib.txt");
    std::string line;
    while (std::getline(in, line)) {
      const size_t eq = line.find('=');
      if (eq == std::string::npos) continue;
      const std::string key = line.substr(0, eq);
      if (key == "doffs") doffs_ = std::stod(line.substr(eq + 1));
      if (key == "baseline") baseline_m_ = std::stod(line.substr(eq + 1)) / 1000.0;
    }
    if (!(baseline_m_ > 0))
      throw Error((root / "calib.txt").string() + ": baseline: expected a positive number (mm)");
    has_depth_ = fs::exists(root / "disp0GT.pfm");
  }
  bool has_gt_depth() const override { return has_depth_; }
  cv::Mat gt_inverse_depth(size_t i, int cam) const override {
    if (i != 0 || !has_depth_) return Dataset::gt_inverse_depth(i, cam);
    if (cam != 0) return {};
    const fs::path p = root_ / "disp0GT.pfm";
    cv::Mat d = read_pfm(p);
    if (d.channels() != 1 || d.cols != rig_.cameras[0].width || d.rows != rig_.cameras[0].height) {
      throw Error(p.string() + ": disparity is " + std::to_string(d.cols) + "x" +
                  std::to_string(d.rows) + ", expected " + std::to_string(rig_.cameras[0].width) +
                  "x" + std::to_string(rig_.cameras[0].height));
    }
    // Z = baseline * f / (d + doffs), so 1/Z = (d + doffs) / (baseline * f); inf marks unknown.
    const double scale = 1.0 / (baseline_m_ * rig_.cameras[0].fx);
    cv::Mat inv(d.size(), CV_32FC1);
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x) {
        const float v = d.at<float>(y, x);
        inv.at<float>(y, x) = std::isfinite(v) && v + doffs_ > 0
                                  ? static_cast<float>((v + doffs_) * scale)
                                  : std::numeric_limits<float>::quiet_NaN();
      }
    return inv;
  }

 private:
  double doffs_ = 0, baseline_m_ = 0;
  bool has_depth_ = false;
};

}  // namespace

Eigen::Isometry3d Dataset::gt_world_from_rig(size_t) const {
  throw Error(root().string() + ": no ground-truth poses in this dataset");
}
Eigen::VectorXd Dataset::gt_rig_params(size_t) const {
  throw Error(root().string() + ": no ground-truth rig parameters in this dataset");
}
Eigen::Isometry3d Dataset::gt_cam_from_rig(size_t, int cam) const {
  return rig().cam_from_rig(cam);
}
cv::Mat Dataset::gt_inverse_depth(size_t, int) const {
  throw Error(root().string() + ": no ground-truth depth in this dataset");
}

DatasetFormat parse_dataset_format(const std::string& name) {
  if (name == "auto") return DatasetFormat::kAuto;
  if (name == "kitti") return DatasetFormat::kKitti;
  if (name == "euroc") return DatasetFormat::kEuroc;
  if (name == "synth") return DatasetFormat::kSynth;
  if (name == "middlebury") return DatasetFormat::kMiddlebury;
  throw Error("--format: expected auto, kitti, euroc, synth or middlebury, found '" + name + "'");
}

const char* dataset_format_name(DatasetFormat f) {
  switch (f) {
    case DatasetFormat::kAuto:
      return "auto";
    case DatasetFormat::kKitti:
      return "kitti";
    case DatasetFormat::kEuroc:
      return "euroc";
    case DatasetFormat::kSynth:
      return "synth";
    case DatasetFormat::kMiddlebury:
      return "middlebury";
  }
  return "?";
}

DatasetFormat detect_dataset_format(const fs::path& root) {
  if (!fs::is_directory(root)) throw Error(root.string() + ": dataset folder not found");
  if (fs::exists(root / "dataset.yaml") && fs::exists(root / "rig.yaml"))
    return DatasetFormat::kSynth;
  if (fs::is_directory(root / "mav0") || fs::exists(root / "cam0" / "data.csv"))
    return DatasetFormat::kEuroc;
  if (fs::exists(root / "calib.txt") && fs::is_directory(root / "image_0"))
    return DatasetFormat::kKitti;
  if (fs::exists(root / "im0.png") && fs::exists(root / "calib.txt"))
    return DatasetFormat::kMiddlebury;
  if (fs::is_directory(root / "image_0") && fs::exists(root / "rig.yaml"))
    throw Error(root.string() +
                ": looks like a synthetic sequence but dataset.yaml is missing "
                "(an interrupted `flexvo synth`?)");
  throw Error(root.string() +
              ": cannot tell the dataset format (expected KITTI calib.txt + image_0/, "
              "EuRoC mav0/, synthetic dataset.yaml + rig.yaml, or Middlebury im0.png + calib.txt)");
}

namespace {

std::unique_ptr<Dataset> open_dataset_unchecked(const fs::path& root, DatasetFormat format,
                                                const DatasetOptions& options) {
  if (format == DatasetFormat::kAuto) format = detect_dataset_format(root);
  switch (format) {
    case DatasetFormat::kKitti:
      return std::make_unique<KittiDataset>(root, false, options);
    case DatasetFormat::kSynth:
      return std::make_unique<KittiDataset>(root, true, options);
    case DatasetFormat::kEuroc:
      return std::make_unique<EurocDataset>(root, options);
    case DatasetFormat::kMiddlebury:
      return std::make_unique<MiddleburyDataset>(root, options);
    case DatasetFormat::kAuto:
      break;
  }
  throw Error(root.string() + ": unknown dataset format");
}

}  // namespace

std::unique_ptr<Dataset> open_dataset(const fs::path& root, DatasetFormat format,
                                      const DatasetOptions& options) {
  try {
    return open_dataset_unchecked(root, format, options);
  } catch (const fs::filesystem_error& e) {
    rethrow_filesystem_error(e);
  }
}

}  // namespace flexvo
