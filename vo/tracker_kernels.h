// Device side of the tracker: the residual kernel over all enabled pairs of one pyramid level
// in one dispatch, then the per-pair second reduction pass, in one submission; only the small
// per-pair sums come back (finished in double here).
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"
#include "track_layouts.h"
#include "vo/frame.h"
#include "vo/keyframe_points.h"
#include "vo/track_options.h"

namespace flexvo {

static_assert(sizeof(gpu::TrackPair) == 104, "TrackPair must match track_layouts.h");
static_assert(sizeof(gpu::TrackResidualParams) == 16, "TrackResidualParams: track_layouts.h");
static_assert(sizeof(gpu::TrackReduceParams) == 8, "TrackReduceParams: track_layouts.h");

inline constexpr int kTrackWidthPose = TRACK_WIDTH_POSE;
inline constexpr int kTrackWidthBright = TRACK_WIDTH_BRIGHT;
inline constexpr int kTrackDebugWidth = TRACK_DEBUG_WIDTH;

// Per-pair sums in the layout of track_layouts.h (46 entries; the brightness part is zero when
// brightness is not estimated).
using PairSums = std::array<double, TRACK_WIDTH_BRIGHT>;

// One pair to evaluate at one level.
struct PairState {
  int key_cam = 0, frame_cam = 0;
  Eigen::Isometry3d camj_from_cami = Eigen::Isometry3d::Identity();
  double gain = 1, bias = 0;
  // > 0: weight this pair's residuals by their points' depth variance (TrackPair::noise_var).
  double noise_var = 0;
};

class TrackKernels {
 public:
  // points_per_invocation: >= 1, or 0 for the device's choice (points_per_invocation_for).
  // reduction: "auto", "subgroup" or "shared" (see TrackerOptions::reduction). Throws
  // flexvo::Error when "subgroup" is asked for on a device that cannot run it.
  TrackKernels(vk::Context& ctx, int workgroup_size, int points_per_invocation,
               const std::string& reduction = "auto");
  bool uses_subgroups() const { return subgroup_; }

  // Records copies of every camera's pyramid of `frame` into the concatenated frame buffers the
  // residual kernel reads (so one dispatch serves any set of frame cameras). The next
  // evaluate() submits them.
  void record_frame(vk::Stream& stream, const GpuFrame& frame);

  // Residuals of `pairs` at `level` (with the frame last given to record_frame), reduced per
  // pair. `brightness` picks the 46-float kernels, otherwise the 29-float ones. With `debug`,
  // per-point records (TRACK_DEBUG_WIDTH floats, pairs in order, points of the pair's keyframe
  // camera in order) are read back too. Adds the GPU time to *gpu_ms when given.
  std::vector<PairSums> evaluate(vk::Stream& stream, const KeyframePoints& points,
                                 const GpuFrame& frame, int level,
                                 const std::vector<PairState>& pairs, bool brightness,
                                 double huber_threshold, std::vector<float>* debug = nullptr,
                                 double* gpu_ms = nullptr);

 private:
  void ensure(vk::Buffer& buffer, size_t bytes);

  vk::Context& ctx_;
  uint32_t workgroup_, per_invocation_;
  bool subgroup_ = false;
  vk::Kernel residual_pose_, residual_bright_, reduce_pose_, reduce_bright_;
  vk::Buffer frame_intensity_, frame_gradient_;
  std::vector<uint32_t> frame_base_;  // first pixel of each camera in the concatenation
  std::vector<bool> frame_cams_;       // per camera: its pyramid was copied (uploaded)
  vk::Buffer pairs_, partials_, sums_, debug_;
};

// Fills one pair record (camj_from_cami as float, level intrinsics, offsets).
gpu::TrackPair make_track_pair(const PairState& pair, const PinholeLevel& frame_cam,
                               uint32_t image_offset, uint32_t point_offset, uint32_t point_count);

}  // namespace flexvo
