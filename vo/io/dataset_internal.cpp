// The parts of the dataset readers every format shares (vo/io/dataset_internal.h).
#include "vo/io/dataset_internal.h"
#include "vo/io/image_file.h"

#include <fstream>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "runtime/error.h"
#include "runtime/excerpt.h"
#include "vo/io/trajectory_io.h"

namespace fs = std::filesystem;

namespace flexvo::dataset_detail {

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

cv::Mat to_gray8(cv::Mat img) {
  if (img.channels() == 3)
    cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4)
    cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256);
  return img.type() == CV_8UC1 ? img : cv::Mat();
}

cv::Mat read_gray(const fs::path& path, const CameraCalibration& cam) {
  std::string why;
  cv::Mat img = image_file::read(path, &why);
  if (img.empty()) throw Error(path.string() + ": cannot read image (" + why + ")");
  img = to_gray8(img);
  if (img.empty())
    throw Error(path.string() + ": unsupported image type (expected 8-bit gray or colour)");
  if (img.cols != cam.width || img.rows != cam.height) {
    throw Error(path.string() + ": image is " + std::to_string(img.cols) + "x" +
                std::to_string(img.rows) + " but the calibration of " + cam.name + " says " +
                std::to_string(cam.width) + "x" + std::to_string(cam.height));
  }
  return img;
}

FrameBundle ImageDataset::frame(size_t i) const {
  FrameBundle b;
  b.timestamp_ns = times_.at(i);
  b.index = static_cast<int>(i);
  for (int c = 0; c < rig_.num_cameras(); ++c)
    b.images.push_back(read_gray(files_.at(i)[c], rig_.cameras[c]));
  return b;
}

void ImageDataset::check_not_empty() const {
  if (times_.empty()) throw Error(root_.string() + ": empty sequence (no frames found)");
}

void ImageDataset::load_gt(const fs::path& path,
                           const std::function<void(const std::string&)>& warn) {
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

}  // namespace flexvo::dataset_detail
