// Reader of the KITTI odometry layout (calib.txt, times.txt, image_K/, optional poses.txt) and of
// the synthetic layout of `flexvo synth` (KITTI plus ground truth, vo/synth/SYNTH_LAYOUT.md).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "runtime/error.h"
#include "vo/io/dataset_internal.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace fs = std::filesystem;

namespace flexvo::dataset_detail {
namespace {

constexpr double kDeg = 3.141592653589793 / 180;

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

}  // namespace

std::unique_ptr<Dataset> open_kitti(const fs::path& root, bool synth,
                                    const DatasetOptions& options) {
  return std::make_unique<KittiDataset>(root, synth, options);
}

}  // namespace flexvo::dataset_detail
