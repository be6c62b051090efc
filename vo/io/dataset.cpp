// The dataset interface: format names and detection, the defaults of the ground-truth queries,
// and open_dataset, which hands each format to its reader (vo/io/dataset_<format>.cpp). Every
// user-caused problem is a flexvo::Error naming the file.
#include "vo/io/dataset.h"

#include <algorithm>

#include "runtime/error.h"
#include "vo/io/dataset_internal.h"

namespace fs = std::filesystem;

namespace flexvo {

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
std::optional<FrameBundle> Dataset::next(FrameDrops*, const std::function<bool()>&) {
  throw Error(root().string() + ": not a live source (read its frames by index)");
}

int64_t FrameDrops::total_queue_full() const {
  int64_t n = 0;
  for (int64_t v : queue_full) n += v;
  return n;
}
int64_t FrameDrops::total_unpaired() const {
  int64_t n = 0;
  for (int64_t v : unpaired) n += v;
  return n;
}
void FrameDrops::add(const FrameDrops& other) {
  queue_full.resize(std::max(queue_full.size(), other.queue_full.size()), 0);
  unpaired.resize(std::max(unpaired.size(), other.unpaired.size()), 0);
  for (size_t c = 0; c < other.queue_full.size(); ++c) queue_full[c] += other.queue_full[c];
  for (size_t c = 0; c < other.unpaired.size(); ++c) unpaired[c] += other.unpaired[c];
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
    case DatasetFormat::kVideo:
      return "video";
    case DatasetFormat::kRosbag:
      return "rosbag";
    case DatasetFormat::kLive:
      return "live";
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

// A folder or file the system refuses to read (permissions, a symbolic link loop, an I/O
// error): the path and the reason, not the library's exception text.
[[noreturn]] void rethrow_filesystem_error(const fs::filesystem_error& e) {
  const std::string path = e.path1().empty() ? std::string("dataset") : e.path1().string();
  throw Error(path + ": cannot read: " + e.code().message());
}

std::unique_ptr<Dataset> open_dataset_unchecked(const fs::path& root, DatasetFormat format,
                                                const DatasetOptions& options) {
  if (format == DatasetFormat::kAuto) format = detect_dataset_format(root);
  switch (format) {
    case DatasetFormat::kKitti:
      return dataset_detail::open_kitti(root, false, options);
    case DatasetFormat::kSynth:
      return dataset_detail::open_kitti(root, true, options);
    case DatasetFormat::kEuroc:
      return dataset_detail::open_euroc(root, options);
    case DatasetFormat::kMiddlebury:
      return dataset_detail::open_middlebury(root, options);
    case DatasetFormat::kAuto:
    case DatasetFormat::kVideo:   // video files are opened by open_video, not as a folder
    case DatasetFormat::kRosbag:  // and bags by open_rosbag
    case DatasetFormat::kLive:    // and cameras by open_cameras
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
