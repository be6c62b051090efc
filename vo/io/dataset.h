// Datasets: one interface over KITTI odometry, EuRoC ASL, the synthetic layout of `flexvo synth`
// (vo/synth/SYNTH_LAYOUT.md), Middlebury 2014 pairs, video files (one per camera) and ROS 1 bags,
// one reader per format (vo/io/dataset_<format>.cpp). A dataset yields frame bundles (one image per
// camera, camera order as in the rig) and, where present, ground truth.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "vo/frame.h"  // FrameBundle

namespace flexvo {

// kVideo and kRosbag are what open_video and open_rosbag return; folders are never detected or
// named as them.
enum class DatasetFormat { kAuto, kKitti, kEuroc, kSynth, kMiddlebury, kVideo, kRosbag };

// "auto", "kitti", "euroc", "synth", "middlebury"; throws flexvo::Error on other names.
DatasetFormat parse_dataset_format(const std::string& name);
const char* dataset_format_name(DatasetFormat format);
// Judged from the folder's contents; throws flexvo::Error naming the folder when no layout fits.
DatasetFormat detect_dataset_format(const std::filesystem::path& root);

struct DatasetOptions {
  // Ground-truth poses from this file (KITTI 3x4, TUM or EuRoC CSV, by content) instead of the
  // dataset's own (KITTI/synth: poses.txt; EuRoC: groundtruth_tum.txt or
  // mav0/state_groundtruth_estimate0/data.csv).
  std::filesystem::path gt_poses;
  // EuRoC and ROS bags: images of different cameras belong to one bundle when their timestamps
  // (a bag: header stamps) differ by at most this much.
  int64_t max_time_diff_ns = 2'000'000;
  // Warnings (documented skips); default: "warning: ..." on stderr.
  std::function<void(const std::string&)> warn;
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual DatasetFormat format() const = 0;
  virtual const std::filesystem::path& root() const = 0;
  virtual const Rig& rig() const = 0;
  virtual size_t size() const = 0;
  virtual int64_t timestamp_ns(size_t i) const = 0;
  // Reads the images of bundle i. Throws flexvo::Error naming the file when an image is
  // unreadable or its size differs from the calibration.
  virtual FrameBundle frame(size_t i) const = 0;

  virtual bool has_gt_poses() const { return false; }
  virtual Eigen::Isometry3d gt_world_from_rig(size_t i) const;
  // Ground-truth rig parameters (radians) in the parameterisation of gt_rig_model().
  virtual bool has_gt_rig_params() const { return false; }
  virtual std::string gt_rig_model() const { return "rigid"; }
  virtual Eigen::VectorXd gt_rig_params(size_t i) const;
  // Ground-truth cam_from_rig per bundle (the flexed rig); defaults to the calibration.
  virtual bool has_gt_cam_from_rig() const { return false; }
  virtual Eigen::Isometry3d gt_cam_from_rig(size_t i, int cam) const;
  // Inverse depth (1/z, 1/m, NaN where unknown) of camera `cam` in bundle i, CV_32FC1; an
  // empty Mat for cameras without ground truth (Middlebury: only camera 0).
  virtual bool has_gt_depth() const { return false; }
  virtual cv::Mat gt_inverse_depth(size_t i, int cam) const;
};

std::unique_ptr<Dataset> open_dataset(const std::filesystem::path& root,
                                      DatasetFormat format = DatasetFormat::kAuto,
                                      const DatasetOptions& options = {});

struct VideoOptions {
  // Frame i is at i / fps seconds when fps > 0; otherwise at the container's timestamp of
  // camera 0's frame i (the videos are paired frame by frame, in lockstep).
  double fps = 0;
  // How errors about the rig name it (`flexvo run` gives the --rig file).
  std::string rig_source = "rig";
  // Warnings; default: "warning: ..." on stderr.
  std::function<void(const std::string&)> warn;
};

// Whether this build reads video files: OpenCV's videoio module was found at configure time.
bool video_input_available();

// One video file per camera of `rig`, in rig order, read with OpenCV's VideoCapture (FFmpeg
// backend where OpenCV has it). Opening decodes every file once to count its frames and record
// their timestamps, so size() and timestamp_ns() are exact; frame(i) then decodes forwards from
// the last frame read (going backwards reopens the files). Throws flexvo::Error naming the file
// when a file is missing or not a readable video, when the files' frame counts differ, when a
// frame's size differs from its camera's calibration, when timestamps do not increase, and,
// naming options.rig_source, when the number of files differs from the rig's cameras; in a build
// without video input (video_input_available()) it always throws.
std::unique_ptr<Dataset> open_video(const std::vector<std::filesystem::path>& videos,
                                    const Rig& rig, const VideoOptions& options = {});

struct RosbagOptions {
  // The image topics (sensor_msgs/Image or sensor_msgs/CompressedImage), one per camera of the
  // rig, in rig order.
  std::vector<std::string> topics;
  // How errors about the rig name it (`flexvo run` gives the --rig file).
  std::string rig_source = "rig";
  // Pairing tolerance (max_time_diff_ns, 2 ms), ground truth (gt_poses: TUM, EuRoC CSV or KITTI,
  // interpolated at the bundles' stamps) and warnings, as for a folder.
  DatasetOptions dataset;
};

// Whether this build reads ROS 1 bags: librosbag_storage and sensor_msgs were found at configure
// time.
bool rosbag_input_available();

// A ROS 1 bag with one image topic per camera of `rig`. Opening reads every message of the
// topics once (header stamps, sizes and encodings: mono8, mono16, bgr8, rgb8, or any image
// cv::imdecode reads in a CompressedImage) and pairs them across topics by header stamp within
// options.dataset.max_time_diff_ns, dropping messages without a partner on every topic (one
// warning counts them); frame(i) then reads and decodes bundle i's messages. Throws
// flexvo::Error naming the bag when it is missing or not a bag, when a topic is not in it (the
// message lists the bag's image topics) or is not an image topic, when a message's encoding is
// not one of those or its size differs from its camera's calibration, and when no message pairs;
// naming options.rig_source when the number of topics differs from the rig's cameras. In a build
// without bag input (rosbag_input_available()) it always throws.
std::unique_ptr<Dataset> open_rosbag(const std::filesystem::path& bag, const Rig& rig,
                                     const RosbagOptions& options);

}  // namespace flexvo
