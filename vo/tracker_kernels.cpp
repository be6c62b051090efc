// Recording and read-back of the tracking kernels.
#include "vo/tracker_kernels.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "runtime/error.h"
#include "vo/packed_pose.h"

namespace flexvo {
namespace {

vk::KernelSpec spec(const char* name, uint32_t buffers, uint32_t push, uint32_t workgroup) {
  vk::KernelSpec s;
  s.name = name;
  s.num_buffers = buffers;
  s.push_constant_bytes = push;
  s.local_size = {workgroup, 1, 1};
  return s;
}

}  // namespace

gpu::TrackPair make_track_pair(const PairState& pair, const PinholeLevel& k, uint32_t image_offset,
                               uint32_t point_offset, uint32_t point_count) {
  gpu::TrackPair p{};
  p.camj_from_cami = pack_pose(pair.camj_from_cami);
  p.fx = static_cast<float>(k.fx);
  p.fy = static_cast<float>(k.fy);
  p.cx = static_cast<float>(k.cx);
  p.cy = static_cast<float>(k.cy);
  p.gain = static_cast<float>(pair.gain);
  p.bias = static_cast<float>(pair.bias);
  p.width = k.width;
  p.height = k.height;
  p.image_offset = image_offset;
  p.point_offset = point_offset;
  p.point_count = point_count;
  p.noise_var = static_cast<float>(pair.noise_var);
  return p;
}

TrackKernels::TrackKernels(vk::Context& ctx, int workgroup_size, int points_per_invocation,
                           const std::string& reduction)
    : ctx_(ctx),
      workgroup_(static_cast<uint32_t>(workgroup_size)),
      per_invocation_(static_cast<uint32_t>(
          points_per_invocation_for(points_per_invocation, ctx.info().type))) {
  // The subgroup variant keeps at most 64 subgroup partials: <= 256 invocations covers any
  // subgroup size >= 4, whatever size the device reports.
  const bool can_subgroup = ctx.info().subgroup_arithmetic && workgroup_ <= 256;
  if (reduction == "subgroup" && !can_subgroup)
    throw Error("reduction: 'subgroup' needs subgroup arithmetic and a workgroup of <= 256, "
                "device " + ctx.info().name + " with workgroup " + std::to_string(workgroup_));
  subgroup_ = reduction == "subgroup" || (reduction == "auto" && can_subgroup);
  const std::string suffix = subgroup_ ? "_subgroup" : "";
  const uint32_t rp = sizeof(gpu::TrackResidualParams), dp = sizeof(gpu::TrackReduceParams);
  const uint32_t nr = TRACK_RESIDUAL_BINDINGS, nd = TRACK_REDUCE_BINDINGS, wg = workgroup_;
  residual_pose_ = vk::Kernel(ctx, spec(("track_residual_pose" + suffix).c_str(), nr, rp, wg));
  residual_bright_ = vk::Kernel(ctx, spec(("track_residual" + suffix).c_str(), nr, rp, wg));
  reduce_pose_ = vk::Kernel(ctx, spec(("track_reduce_pose" + suffix).c_str(), nd, dp, wg));
  reduce_bright_ = vk::Kernel(ctx, spec(("track_reduce" + suffix).c_str(), nd, dp, wg));
  debug_ = vk::Buffer(ctx, 16);
}

void TrackKernels::ensure(vk::Buffer& buffer, size_t bytes) {
  bytes = std::max<size_t>(bytes, 16);
  if (!buffer || buffer.size() < bytes) buffer = vk::Buffer(ctx_, bytes + bytes / 4);
}

void TrackKernels::record_frame(vk::Stream& stream, const GpuFrame& frame) {
  frame_base_.clear();
  frame_cams_.clear();
  uint32_t total = 0;
  std::vector<uint32_t> pixels;
  for (int c = 0; c < frame.num_cameras(); ++c) {
    const auto& pyr = frame.layout(c);
    frame_cams_.push_back(frame.uploaded(c));
    frame_base_.push_back(total);
    pixels.push_back(pyr.offsets.back() + pyr.sizes.back().width * pyr.sizes.back().height);
    total += pixels.back();
  }
  ensure(frame_intensity_, size_t(total) * sizeof(float));
  ensure(frame_gradient_, size_t(total) * 2 * sizeof(float));
  for (int c = 0; c < frame.num_cameras(); ++c) {
    if (!frame_cams_[c]) continue;  // not uploaded: no pair of this frame may read it
    stream.copy(frame.pyramid(c).intensity, frame_intensity_, size_t(pixels[c]) * sizeof(float),
                0, size_t(frame_base_[c]) * sizeof(float));
    stream.copy(frame.pyramid(c).gradient, frame_gradient_,
                size_t(pixels[c]) * 2 * sizeof(float), 0,
                size_t(frame_base_[c]) * 2 * sizeof(float));
  }
}

std::vector<PairSums> TrackKernels::evaluate(vk::Stream& stream, const KeyframePoints& points,
                                             const GpuFrame& frame, int level,
                                             const std::vector<PairState>& pairs, bool brightness,
                                             double huber_threshold, std::vector<float>* debug,
                                             double* gpu_ms) {
  if (static_cast<int>(frame_base_.size()) != frame.num_cameras())
    throw Error("TrackKernels::evaluate: record_frame() was not called for this frame");
  std::vector<PairSums> out(pairs.size());
  for (auto& s : out) s.fill(0.0);
  if (pairs.empty()) return out;
  const uint32_t per_group = workgroup_ * per_invocation_;
  std::vector<gpu::TrackPair> records;
  uint32_t partial = 0, debug_records = 0, max_groups = 0;
  for (const auto& pr : pairs) {
    if (!frame_cams_.at(pr.frame_cam))
      throw Error("TrackKernels::evaluate: camera " + std::to_string(pr.frame_cam) +
                  " of the frame was not uploaded");
    const auto& pyr = frame.pyramid(pr.frame_cam);
    gpu::TrackPair rec = make_track_pair(
        pr, frame.intrinsics(pr.frame_cam)[level], frame_base_[pr.frame_cam] + pyr.offsets[level],
        points.offset(pr.key_cam, level), points.count(pr.key_cam, level));
    const uint32_t groups = (rec.point_count + per_group - 1) / per_group;
    rec.partial_offset = partial;
    rec.debug_offset = debug_records;
    partial += groups;
    debug_records += rec.point_count;
    max_groups = std::max(max_groups, groups);
    records.push_back(rec);
  }
  // Every pair's points in one workgroup: each pair's partial is its sum.
  const bool one_group_each = max_groups == 1 && partial == pairs.size();
  const int width = brightness ? kTrackWidthBright : kTrackWidthPose;
  ensure(pairs_, records.size() * sizeof(gpu::TrackPair));
  pairs_.upload(records.data(), records.size() * sizeof(gpu::TrackPair));
  ensure(partials_, size_t(std::max<uint32_t>(partial, 1)) * width * sizeof(float));
  ensure(sums_, pairs.size() * width * sizeof(float));
  if (debug) ensure(debug_, size_t(std::max<uint32_t>(debug_records, 1)) * kTrackDebugWidth * 4);

  gpu::TrackResidualParams rp{static_cast<uint32_t>(pairs.size()), per_invocation_,
                              static_cast<float>(huber_threshold), debug ? 1u : 0u};
  gpu::TrackReduceParams dp{static_cast<uint32_t>(pairs.size()), per_group};
  stream.begin_stage("track_residual");
  if (max_groups > 0)
    stream.dispatch(brightness ? residual_bright_ : residual_pose_,
                    {{TRACK_RESIDUAL_POINTS, &points.buffer()},
                     {TRACK_RESIDUAL_INTENSITY, &frame_intensity_},
                     {TRACK_RESIDUAL_GRADIENT, &frame_gradient_},
                     {TRACK_RESIDUAL_PAIRS, &pairs_},
                     {TRACK_RESIDUAL_PARTIALS, &partials_},
                     {TRACK_RESIDUAL_DEBUG, &debug_},
                     {TRACK_RESIDUAL_POINT_VAR, &points.variance_buffer()}},
                    rp, {max_groups, static_cast<uint32_t>(pairs.size()), 1});
  // Where every pair's points fit one workgroup (the coarse levels) pair p's partial, at
  // partial_offset p, is already its sum: the second pass would add zeros to it (the same
  // values; a -0 would come back +0), so it is left out and the partials are read back.
  if (!one_group_each)
    stream.dispatch(brightness ? reduce_bright_ : reduce_pose_,
                    {{TRACK_REDUCE_PAIRS, &pairs_},
                     {TRACK_REDUCE_PARTIALS, &partials_},
                     {TRACK_REDUCE_SUMS, &sums_}},
                    dp, {static_cast<uint32_t>(pairs.size()), 1, 1});
  stream.end_stage();
  stream.submit_and_wait();
  if (gpu_ms)
    for (const auto& t : stream.stage_times())
      if (std::isfinite(t.gpu_ms)) *gpu_ms += t.gpu_ms;

  const auto sums =
      (one_group_each ? partials_ : sums_).download_vector<float>(pairs.size() * width);
  for (size_t p = 0; p < pairs.size(); ++p)
    for (int c = 0; c < width; ++c) out[p][c] = sums[p * width + c];
  if (debug) *debug = debug_.download_vector<float>(size_t(debug_records) * kTrackDebugWidth);
  return out;
}

}  // namespace flexvo
