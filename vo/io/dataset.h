// Datasets: one interface over KITTI odometry, EuRoC ASL, the synthetic layout of `flexvo synth`
// (vo/synth/SYNTH_LAYOUT.md), Middlebury 2014 pairs, video files (one per camera), ROS 1 bags and
// live cameras, one reader per format (vo/io/dataset_<format>.cpp). A dataset yields frame
// bundles (one image per camera, camera order as in the rig) and, where present, ground truth.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "rigs/rig.h"
#include "vo/frame.h"  // FrameBundle

namespace flexvo {

// kVideo, kRosbag and kLive are what open_video, open_rosbag and open_cameras return; folders
// are never detected or named as them.
enum class DatasetFormat { kAuto, kKitti, kEuroc, kSynth, kMiddlebury, kVideo, kRosbag, kLive };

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

// Frames a live source dropped, per camera in rig order, by reason.
struct FrameDrops {
  // The camera's queue was full (the odometry is slower than the camera): its oldest frame went.
  std::vector<int64_t> queue_full;
  // No frame of every other camera lay within the sync tolerance (or, at the end, none came).
  std::vector<int64_t> unpaired;
  int64_t total_queue_full() const;
  int64_t total_unpaired() const;
  // Adds `other` camera by camera.
  void add(const FrameDrops& other);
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

  // A live source (open_cameras) has no index: size() is 0, frame(i) throws, and the bundles
  // come from next(), in the order the cameras deliver them.
  virtual bool is_live() const { return false; }
  // The next bundle of a live source (index: its count so far), waiting for it; std::nullopt
  // once a camera has ended or when `stop` (polled every few tens of ms while waiting) returns
  // true. `drops`, when given, is set to the frames dropped since the previous next(). Throws
  // flexvo::Error naming the camera when a capture fails; a dataset that is not live throws.
  virtual std::optional<FrameBundle> next(FrameDrops* drops, const std::function<bool()>& stop);
  // Stops a live source's capture (next() then gives std::nullopt); also done by the end of
  // next() and by the destructor. Nothing for other datasets.
  virtual void close() {}
  // Every frame a live source dropped so far (once closed: also the frames still queued, as
  // unpaired), and, per camera, how many it captured; captured = bundles given + dropped.
  virtual FrameDrops drops_total() const { return {}; }
  virtual std::vector<int64_t> frames_captured() const { return {}; }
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
// PNG or JPEG in a CompressedImage, vo/io/image_file.h) and pairs them across topics by header stamp within
// options.dataset.max_time_diff_ns, dropping messages without a partner on every topic (one
// warning counts them); frame(i) then reads and decodes bundle i's messages. Throws
// flexvo::Error naming the bag when it is missing or not a bag, when a topic is not in it (the
// message lists the bag's image topics) or is not an image topic, when a message's encoding is
// not one of those or its size differs from its camera's calibration, and when no message pairs;
// naming options.rig_source when the number of topics differs from the rig's cameras. In a build
// without bag input (rosbag_input_available()) it always throws.
std::unique_ptr<Dataset> open_rosbag(const std::filesystem::path& bag, const Rig& rig,
                                     const RosbagOptions& options);

// Live cameras, one source per camera of the rig in rig order: a V4L2 device (an index N for
// /dev/videoN, or a path) or a GStreamer pipeline ending in appsink, each read by OpenCV's
// VideoCapture in a capture thread of its own.
struct CameraSource {
  enum class Kind { kV4l2, kGstreamer };
  Kind kind = Kind::kV4l2;
  std::string spec;  // "0", "/dev/video0", or the pipeline
  // How errors name it (`flexvo run`: "--camera 0", "--gstreamer #2"); default "camera SPEC" or
  // "GStreamer pipeline N" (counted from 1).
  std::string name;
};

struct LiveOptions {
  // Frames held per camera between its capture thread and the odometry.
  size_t queue_frames = 4;
  // When a queue is full: drop the camera's oldest frame (a live camera), or wait for room
  // (false: a recorded source replayed through GStreamer, which must not lose frames).
  bool drop_when_full = true;
  // Frames of different cameras belong to one bundle when their timestamps differ by at most
  // this much; < 0: half the frame period of the slowest camera (its CAP_PROP_FPS, or `fps`),
  // half of 1/30 s where no camera tells its rate.
  int64_t sync_tolerance_ns = -1;
  // > 0: the k-th frame of every camera is at k / fps seconds (cameras triggered together, or a
  // replay); otherwise timestamps come from the capture (see open_cameras).
  double fps = 0;
  // How errors about the rig name it (`flexvo run` gives the --rig file).
  std::string rig_source = "rig";
};

// Whether this build's OpenCV has the backend (cv::videoio_registry, at run time): "V4L2" for
// Kind::kV4l2, "GStreamer" for kGstreamer. False in a build without videoio.
bool camera_backend_available(CameraSource::Kind kind);
const char* camera_backend_name(CameraSource::Kind kind);

// A live source (is_live()) over one camera source per camera of `rig`. Opening checks that the
// backend exists, that every source opens and that its frame size (V4L2: asked for at the
// calibration's size) is the calibration's, and starts one capture thread per camera; next()
// pairs their frames by timestamp (options.sync_tolerance_ns) and counts every frame dropped.
// Timestamps: V4L2: the driver's capture time (CAP_PROP_POS_MSEC, CLOCK_MONOTONIC), or the
// steady clock when grab() returned where the driver gives none; GStreamer: the steady clock when
// grab() returned (OpenCV gives no buffer timestamp); options.fps numbers the frames instead.
// The source ends when a camera ends (a finite pipeline's end of stream). Throws flexvo::Error
// naming the camera (CameraSource::name) when its backend is missing, it does not open, or its
// frame size differs from its calibration; naming options.rig_source when the number of sources
// differs from the rig's cameras. In a build without video input it always throws.
std::unique_ptr<Dataset> open_cameras(const std::vector<CameraSource>& cameras, const Rig& rig,
                                      const LiveOptions& options = {});

}  // namespace flexvo
