// Device frames: pyramids per camera.
#include "vo/frame.h"

#include <atomic>
#include <cmath>
#include <sstream>
#include <string>

#include "runtime/error.h"

namespace flexvo {

std::vector<PinholeLevel> pinhole_levels(const CameraCalibration& cam, int levels) {
  std::vector<PinholeLevel> out;
  const auto sizes = vk::pyramid_sizes(cam.width, cam.height, levels);
  double scale = 1.0;
  for (int l = 0; l < levels; ++l) {
    PinholeLevel p;
    p.fx = cam.fx * scale;
    p.fy = cam.fy * scale;
    p.cx = (cam.cx + 0.5) * scale - 0.5;
    p.cy = (cam.cy + 0.5) * scale - 0.5;
    p.width = sizes[l].width;
    p.height = sizes[l].height;
    out.push_back(p);
    scale *= 0.5;
  }
  return out;
}

CameraCalibration scaled_pinhole(const CameraCalibration& cam, double scale) {
  const long w = std::lround(cam.width * scale), h = std::lround(cam.height * scale);
  if (w < 16 || h < 16) {
    std::ostringstream s;
    s << scale;
    throw Error("image_scale " + s.str() + ": camera " + cam.name + " would be " +
                std::to_string(w) + "x" + std::to_string(h) + " pixels (from " +
                std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                "); expected at least 16 pixels a side");
  }
  CameraCalibration out = cam;
  const double sx = double(w) / cam.width, sy = double(h) / cam.height;
  out.width = static_cast<int>(w);
  out.height = static_cast<int>(h);
  out.fx = cam.fx * sx;
  out.fy = cam.fy * sy;
  out.cx = (cam.cx + 0.5) * sx - 0.5;
  out.cy = (cam.cy + 0.5) * sy - 0.5;
  return out;
}

void check_camera_image(const cv::Mat& im, size_t cam, uint32_t width, uint32_t height) {
  if (im.type() != CV_8UC1 || im.cols != int(width) || im.rows != int(height))
    throw Error("camera " + std::to_string(cam) + ": image is " + std::to_string(im.cols) + "x" +
                std::to_string(im.rows) + " (type " + std::to_string(im.type()) +
                "), expected 8-bit grey " + std::to_string(width) + "x" +
                std::to_string(height) + " as in the calibration");
}

GpuFrame::GpuFrame(vk::Context& ctx, const vk::ImageOps& ops, const Rig& rig, int levels)
    : ops_(ops), levels_(levels) {
  (void)ctx;
  for (const auto& cam : rig.cameras) {
    pyramids_.push_back(ops.make_pyramid(cam.width, cam.height, levels));
    intrinsics_.push_back(pinhole_levels(cam, levels));
  }
  uploaded_.assign(pyramids_.size(), false);
  serials_.assign(pyramids_.size(), 0);
}

size_t GpuFrame::upload_and_record(vk::Stream& stream, const std::vector<cv::Mat>& images,
                                   const std::vector<bool>* which) {
  if (images.size() != pyramids_.size())
    throw Error("frame has " + std::to_string(images.size()) + " image(s) but the rig has " +
                std::to_string(pyramids_.size()) + " camera(s)");
  if (which && which->size() != pyramids_.size())
    throw Error("GpuFrame: " + std::to_string(which->size()) + " camera flag(s) for a rig of " +
                std::to_string(pyramids_.size()) + " camera(s)");
  // Every image is checked, the ones uploaded later too: a wrong size is this frame's error.
  for (size_t c = 0; c < images.size(); ++c) {
    const auto& s = pyramids_[c].sizes[0];
    check_camera_image(images[c], c, s.width, s.height);
  }
  uploaded_.assign(pyramids_.size(), false);
  size_t bytes = 0;
  for (size_t c = 0; c < images.size(); ++c)
    if (!which || (*which)[c]) bytes += upload_camera(stream, c, images[c]);
  return bytes;
}

size_t GpuFrame::upload_rest(vk::Stream& stream, const std::vector<cv::Mat>& images) {
  if (images.size() != pyramids_.size())
    throw Error("frame has " + std::to_string(images.size()) + " image(s) but the rig has " +
                std::to_string(pyramids_.size()) + " camera(s)");
  size_t bytes = 0;
  for (size_t c = 0; c < images.size(); ++c) {
    if (uploaded_[c]) continue;
    const auto& s = pyramids_[c].sizes[0];
    check_camera_image(images[c], c, s.width, s.height);
    bytes += upload_camera(stream, c, images[c]);
  }
  return bytes;
}

size_t GpuFrame::upload_camera(vk::Stream& stream, size_t cam, const cv::Mat& image) {
  ops_.upload_u8(pyramids_[cam], image.ptr<uint8_t>(), static_cast<uint32_t>(image.step[0]));
  ops_.record_build(stream, pyramids_[cam]);
  uploaded_[cam] = true;
  static std::atomic<uint64_t> next_serial{1};
  serials_[cam] = next_serial++;
  return image.total() * image.elemSize();
}

const vk::GpuPyramid& GpuFrame::pyramid(int cam) const {
  if (cam < 0 || cam >= num_cameras())
    throw Error("GpuFrame: camera " + std::to_string(cam) + " of a rig of " +
                std::to_string(num_cameras()) + " camera(s)");
  if (!uploaded_[cam])
    throw Error("GpuFrame: camera " + std::to_string(cam) + " holds no image of this frame");
  return pyramids_[cam];
}

}  // namespace flexvo
