// What the dataset readers of vo/io/ share (not installed): file checks, timestamps, image
// reading, the ImageDataset base every reader derives from, and one factory per format.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "vo/io/dataset.h"

namespace flexvo::dataset_detail {

// "NNNNNN.<ext>" for frame i.
std::string frame_file(size_t i, const char* ext);
// Throw flexvo::Error "<path>: <what> folder not found" / "<path>: <what> not found".
void require_dir(const std::filesystem::path& p, const std::string& what);
void require_file(const std::filesystem::path& p, const std::string& what);
// The options' warning callback, or "warning: ..." on stderr.
std::function<void(const std::string&)> warner(const DatasetOptions& o);
// times.txt: one time in seconds per line, increasing.
std::vector<int64_t> read_times(const std::filesystem::path& path);
// NNNNNN.png files in a KITTI-style image folder.
size_t count_frame_images(const std::filesystem::path& dir);
// "image_0/" for ".../image_0/000000.png".
std::string dir_name(const std::filesystem::path& file);
// The 8-bit grey form of an image (BGR, BGRA and 16-bit inputs converted), or an empty Mat for
// any other type. Every reader converts through it, so all give the pipeline the same grey.
cv::Mat to_gray8(cv::Mat img);
// An 8-bit grey image of the calibrated size (colour and 16-bit inputs are converted).
cv::Mat read_gray(const std::filesystem::path& path, const CameraCalibration& cam);

// Configuration-like files (dataset.yaml) are read whole; a bigger one is not one.
constexpr uintmax_t kMaxTextFileBytes = 1 << 20;

// Shared by every reader: bundles of image paths with timestamps, optional GT poses.
class ImageDataset : public Dataset {
 public:
  DatasetFormat format() const override { return format_; }
  const std::filesystem::path& root() const override { return root_; }
  const Rig& rig() const override { return rig_; }
  size_t size() const override { return times_.size(); }
  int64_t timestamp_ns(size_t i) const override { return times_.at(i); }
  FrameBundle frame(size_t i) const override;
  bool has_gt_poses() const override { return !gt_poses_.empty(); }
  Eigen::Isometry3d gt_world_from_rig(size_t i) const override {
    if (gt_poses_.empty()) return Dataset::gt_world_from_rig(i);
    return gt_poses_.at(i);
  }

 protected:
  void check_not_empty() const;
  // Loads poses from `path` (KITTI: one per frame; TUM/EuRoC: interpolated at the bundles).
  void load_gt(const std::filesystem::path& path,
               const std::function<void(const std::string&)>& warn);

  DatasetFormat format_ = DatasetFormat::kKitti;
  std::filesystem::path root_;
  Rig rig_;
  std::vector<int64_t> times_;
  std::vector<std::vector<std::filesystem::path>> files_;  // [bundle][camera]
  std::vector<Eigen::Isometry3d> gt_poses_;
};

// One reader per format (vo/io/dataset_<format>.cpp). `synth`: the synthetic layout, which is
// KITTI's plus ground truth.
std::unique_ptr<Dataset> open_kitti(const std::filesystem::path& root, bool synth,
                                    const DatasetOptions& options);
std::unique_ptr<Dataset> open_euroc(const std::filesystem::path& root,
                                    const DatasetOptions& options);
std::unique_ptr<Dataset> open_middlebury(const std::filesystem::path& root,
                                         const DatasetOptions& options);
// open_video is public (vo/io/dataset.h): its reader is vo/io/dataset_video.cpp. There, the
// timestamps of one video's frames: throws flexvo::Error naming the file and the frame when one
// does not come after the one before (here for the tests: VideoWriter only writes good ones).
void check_video_times(const std::vector<int64_t>& times, const std::filesystem::path& video);

}  // namespace flexvo::dataset_detail
