// Device frames: pyramids per camera.
#include "vo/frame.h"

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

GpuFrame::GpuFrame(vk::Context& ctx, const vk::ImageOps& ops, const Rig& rig, int levels)
    : ops_(ops), levels_(levels) {
  (void)ctx;
  for (const auto& cam : rig.cameras) {
    pyramids_.push_back(ops.make_pyramid(cam.width, cam.height, levels));
    intrinsics_.push_back(pinhole_levels(cam, levels));
  }
}

void GpuFrame::upload_and_record(vk::Stream& stream, const std::vector<cv::Mat>& images) {
  if (images.size() != pyramids_.size())
    throw Error("frame has " + std::to_string(images.size()) + " image(s) but the rig has " +
                std::to_string(pyramids_.size()) + " camera(s)");
  for (size_t c = 0; c < images.size(); ++c) {
    const cv::Mat& im = images[c];
    const auto& s = pyramids_[c].sizes[0];
    if (im.type() != CV_8UC1 || im.cols != int(s.width) || im.rows != int(s.height))
      throw Error("camera " + std::to_string(c) + ": image is " + std::to_string(im.cols) + "x" +
                  std::to_string(im.rows) + " (type " + std::to_string(im.type()) +
                  "), expected 8-bit grey " + std::to_string(s.width) + "x" +
                  std::to_string(s.height) + " as in the calibration");
    ops_.upload_u8(pyramids_[c], im.ptr<uint8_t>(), static_cast<uint32_t>(im.step[0]));
    ops_.record_build(stream, pyramids_[c]);
  }
}

}  // namespace flexvo
