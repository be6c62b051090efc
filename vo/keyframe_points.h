// The keyframe's semi-dense tracking points of every camera and pyramid level, selected once
// per keyframe and kept on the device in one buffer (vec4: normalised x, normalised y,
// inverse depth, keyframe intensity), with per-(camera, level) offsets, and each point's
// inverse-depth variance in a second buffer of one float per point (same index).
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/context.h"
#include "vo/frame.h"
#include "vo/point_select.h"
#include "vo/track_options.h"

namespace flexvo {

// Host copy of one camera's pyramid (intensity and interleaved gradients, all levels).
struct HostPyramid {
  std::vector<vk::LevelSize> sizes;
  std::vector<uint32_t> offsets;  // in pixels
  std::vector<float> intensity;
  std::vector<float> gradient;  // 2 floats per pixel
};

// Reads one camera's pyramid back from the device (the caller has waited for its build).
HostPyramid download_pyramid(const vk::GpuPyramid& pyramid);

// What the selection reads of a keyframe's images (the host copy of each camera's pyramid and
// its selection grids), kept for the next selection from the same images with other depth (the
// pan settling tracks one keyframe's images against a dozen candidate depths). An entry is used
// only for the upload it was made from (GpuFrame::upload_serial) and the same grid options.
struct KeyframeImageCache {
  struct Camera {
    uint64_t serial = 0;
    int block_size = 0;
    double gradient_offset = 0, min_gradient = 0;
    HostPyramid pyramid;               // its intensities (the gradients are in the grids)
    std::vector<SelectionGrid> grids;  // per level
  };
  std::vector<Camera> cameras;
};

class KeyframePoints {
 public:
  KeyframePoints() = default;
  // inv_depth_per_cam: level-0 inverse depth per camera (CV_32F, NaN = none), pooled down the
  // pyramid for the coarser levels. Selects on the host from the keyframe's pyramids (read
  // back once) and uploads all points into one device buffer. var_per_cam: the variance of
  // each inverse depth (CV_32F, same size), pooled alike; empty: every variance is 0.
  // With `cache`, the images' part of the selection is taken from it where it holds this
  // upload of the keyframe, and left in it for the next call: the same points either way.
  KeyframePoints(vk::Context& ctx, const GpuFrame& keyframe,
                 const std::vector<cv::Mat>& inv_depth_per_cam, const PointSelectOptions& options,
                 const std::vector<cv::Mat>& var_per_cam = {},
                 KeyframeImageCache* cache = nullptr);

  int num_cameras() const { return static_cast<int>(offsets_.size()); }
  int num_levels() const { return offsets_.empty() ? 0 : static_cast<int>(offsets_[0].size()); }
  uint32_t offset(int cam, int level) const { return offsets_[cam][level]; }
  uint32_t count(int cam, int level) const { return counts_[cam][level]; }
  uint32_t total() const { return static_cast<uint32_t>(packed_.size()); }
  // Device layout per point, and the pixel each came from (same index).
  const std::vector<std::array<float, 4>>& packed() const { return packed_; }
  const std::vector<SelectedPoint>& pixels() const { return pixels_; }
  const vk::Buffer& buffer() const { return buffer_; }
  const vk::Buffer& variance_buffer() const { return var_buffer_; }

 private:
  std::vector<std::vector<uint32_t>> offsets_, counts_;
  std::vector<std::array<float, 4>> packed_;
  std::vector<SelectedPoint> pixels_;
  vk::Buffer buffer_, var_buffer_;
};

}  // namespace flexvo
