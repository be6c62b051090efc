// A frame: the bundle of camera images the pipeline is given, and its form on the device: one
// image pyramid (intensity + gradients) per camera, plus the pinhole intrinsics of every level
// (c_l = (c_0 + 0.5) / 2^l - 0.5, f_l = f_0 / 2^l).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "rigs/rig.h"
#include "runtime/image_ops.h"

namespace flexvo {

// The pipeline's input: the images of one instant, as a dataset reader or an embedding
// program delivers them.
struct FrameBundle {
  int64_t timestamp_ns = 0;
  int index = 0;
  std::vector<cv::Mat> images;  // CV_8UC1, one per camera in rig order
};

struct PinholeLevel {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  uint32_t width = 0, height = 0;
};

// Intrinsics of every pyramid level for a pinhole camera (distorted inputs are undistorted to
// pinhole first, so the pipeline only ever sees pinhole cameras).
std::vector<PinholeLevel> pinhole_levels(const CameraCalibration& cam, int levels);

// A pinhole camera resampled to round(scale * size) (the odometry's image_scale): the same
// pixel-centre convention as the pyramid levels, c' = (c + 0.5) s' - 0.5 and f' = f s', with s'
// the exact ratio of the rounded size per axis. Throws flexvo::Error when a side would be
// shorter than 16 px.
CameraCalibration scaled_pinhole(const CameraCalibration& cam, double scale);

// Throws flexvo::Error unless `image` is 8-bit grey of width x height ("camera C: image is
// ..., expected ... as in the calibration").
void check_camera_image(const cv::Mat& image, size_t cam, uint32_t width, uint32_t height);

class GpuFrame {
 public:
  GpuFrame(vk::Context& ctx, const vk::ImageOps& ops, const Rig& rig, int levels);

  // Uploads one 8-bit grey image per camera (CV_8UC1, sizes as in the rig) and records the
  // pyramid builds into `stream` (the caller submits). With `which` (one flag per camera) only
  // the marked cameras are uploaded; the others hold no image of this frame until
  // upload_rest() (pyramid() throws for them), so a frame whose other cameras may never be
  // read costs only the cameras that are. Returns the bytes uploaded.
  size_t upload_and_record(vk::Stream& stream, const std::vector<cv::Mat>& images,
                           const std::vector<bool>* which = nullptr);
  // Uploads the cameras the last upload_and_record left out, from the same images; returns the
  // bytes uploaded, 0 if it recorded nothing (the caller submits).
  size_t upload_rest(vk::Stream& stream, const std::vector<cv::Mat>& images);

  int num_cameras() const { return static_cast<int>(pyramids_.size()); }
  int num_levels() const { return levels_; }
  bool uploaded(int cam) const { return uploaded_.at(cam); }
  // A number for the image camera `cam` holds, unique among every upload of every GpuFrame of
  // the process (0: none yet): equal serials, equal pyramids.
  uint64_t upload_serial(int cam) const { return serials_.at(cam); }
  // Camera `cam`'s pyramid; throws flexvo::Error unless it holds this frame's image.
  const vk::GpuPyramid& pyramid(int cam) const;
  // Its sizes and offsets only, uploaded or not (its buffers may hold another frame's image).
  const vk::GpuPyramid& layout(int cam) const { return pyramids_.at(cam); }
  const std::vector<PinholeLevel>& intrinsics(int cam) const { return intrinsics_[cam]; }

 private:
  const vk::ImageOps& ops_;
  int levels_;
  std::vector<vk::GpuPyramid> pyramids_;
  std::vector<bool> uploaded_;  // per camera: holds the last upload's image
  std::vector<uint64_t> serials_;
  size_t upload_camera(vk::Stream& stream, size_t cam, const cv::Mat& image);
  std::vector<std::vector<PinholeLevel>> intrinsics_;
};

}  // namespace flexvo
