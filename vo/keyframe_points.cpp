// Keyframe point selection over cameras and levels, uploaded once per keyframe.
#include "vo/keyframe_points.h"

#include <string>

#include "runtime/error.h"

namespace flexvo {

HostPyramid download_pyramid(const vk::GpuPyramid& pyramid) {
  HostPyramid h;
  h.sizes = pyramid.sizes;
  h.offsets = pyramid.offsets;
  const size_t total =
      size_t(pyramid.offsets.back()) + size_t(pyramid.sizes.back().width) * pyramid.sizes.back().height;
  h.intensity = pyramid.intensity.download_vector<float>(total);
  h.gradient = pyramid.gradient.download_vector<float>(2 * total);
  return h;
}

KeyframePoints::KeyframePoints(vk::Context& ctx, const GpuFrame& keyframe,
                               const std::vector<cv::Mat>& inv_depth_per_cam,
                               const PointSelectOptions& options,
                               const std::vector<cv::Mat>& var_per_cam,
                               KeyframeImageCache* cache) {
  const int cams = keyframe.num_cameras(), levels = keyframe.num_levels();
  if (static_cast<int>(inv_depth_per_cam.size()) != cams)
    throw Error("keyframe inverse depth: " + std::to_string(inv_depth_per_cam.size()) +
                " map(s) for a rig of " + std::to_string(cams) + " camera(s)");
  if (!var_per_cam.empty() && static_cast<int>(var_per_cam.size()) != cams)
    throw Error("keyframe inverse-depth variance: " + std::to_string(var_per_cam.size()) +
                " map(s) for a rig of " + std::to_string(cams) + " camera(s)");
  std::vector<float> variances;
  offsets_.assign(cams, std::vector<uint32_t>(levels, 0));
  counts_.assign(cams, std::vector<uint32_t>(levels, 0));
  // Every map is checked against its camera's size before any image is read.
  for (int c = 0; c < cams; ++c) {
    const auto& size0 = keyframe.layout(c).sizes[0];
    const cv::Mat& depth = inv_depth_per_cam[c];
    if (depth.type() != CV_32F || depth.cols != int(size0.width) || depth.rows != int(size0.height))
      throw Error("keyframe inverse depth of camera " + std::to_string(c) + ": got " +
                  std::to_string(depth.cols) + "x" + std::to_string(depth.rows) + " type " +
                  std::to_string(depth.type()) + ", expected CV_32F " +
                  std::to_string(size0.width) + "x" + std::to_string(size0.height));
    if (!var_per_cam.empty()) {
      const cv::Mat& var = var_per_cam[c];
      if (var.type() != CV_32F || var.size() != depth.size())
        throw Error("keyframe inverse-depth variance of camera " + std::to_string(c) + ": got " +
                    std::to_string(var.cols) + "x" + std::to_string(var.rows) + " type " +
                    std::to_string(var.type()) + ", expected CV_32F " +
                    std::to_string(depth.cols) + "x" + std::to_string(depth.rows));
    }
  }
  KeyframeImageCache local;
  if (!cache) cache = &local;
  cache->cameras.resize(cams);
  for (int c = 0; c < cams; ++c) {
    cv::Mat depth = inv_depth_per_cam[c];
    cv::Mat var;
    if (!var_per_cam.empty()) var = var_per_cam[c];
    KeyframeImageCache::Camera& held = cache->cameras[c];
    const vk::GpuPyramid& gpu_pyramid = keyframe.pyramid(c);  // throws for a camera not uploaded
    if (held.serial == 0 || held.serial != keyframe.upload_serial(c) ||
        held.block_size != options.block_size || held.gradient_offset != options.gradient_offset ||
        held.min_gradient != options.min_gradient || int(held.grids.size()) != levels) {
      held.serial = keyframe.upload_serial(c);
      held.block_size = options.block_size;
      held.gradient_offset = options.gradient_offset;
      held.min_gradient = options.min_gradient;
      held.pyramid = download_pyramid(gpu_pyramid);
      held.grids.clear();
      for (int l = 0; l < levels; ++l) {
        const auto& s = held.pyramid.sizes[l];
        held.grids.push_back(selection_grid(
            held.pyramid.gradient.data() + 2 * size_t(held.pyramid.offsets[l]), s.width, s.height,
            options));
      }
      std::vector<float>().swap(held.pyramid.gradient);  // the grids hold what is needed of it
    }
    const HostPyramid& pyr = held.pyramid;
    for (int l = 0; l < levels; ++l) {
      if (l > 0) pool_inverse_depth(depth, var, options.max_depth_spread, &depth,
                                    var.empty() ? nullptr : &var);
      const auto pts = select_points(held.grids[l], pyr.intensity.data() + pyr.offsets[l], depth,
                                     options, var);
      const PinholeLevel& k = keyframe.intrinsics(c)[l];
      offsets_[c][l] = static_cast<uint32_t>(packed_.size());
      counts_[c][l] = static_cast<uint32_t>(pts.size());
      for (const auto& p : pts) {
        packed_.push_back({static_cast<float>((p.x - k.cx) / k.fx),
                           static_cast<float>((p.y - k.cy) / k.fy), p.inv_depth, p.intensity});
        pixels_.push_back(p);
        variances.push_back(p.inv_depth_var);
      }
    }
    // Without a caller's cache one camera's copy at a time, as before there was a cache.
    if (cache == &local) held = {};
  }
  // An empty keyframe still gets a (tiny) buffer so the kernels always have a binding.
  buffer_ = vk::Buffer(ctx, std::max<size_t>(16, packed_.size() * sizeof(packed_[0])));
  if (!packed_.empty()) buffer_.upload(packed_.data(), packed_.size() * sizeof(packed_[0]));
  var_buffer_ = vk::Buffer(ctx, std::max<size_t>(16, variances.size() * sizeof(float)));
  if (!variances.empty()) var_buffer_.upload(variances.data(), variances.size() * sizeof(float));
}

}  // namespace flexvo
