// Double-precision CPU references of the depth kernels (depth_search, depth_fuse,
// depth_regularise), written for clarity; the parity tests compare the GPU against them.
#pragma once

#include <vector>

#include "depth_layouts.h"

namespace flexvo::reference {

struct SearchResult {
  int status = FLEXVO_OBS_SKIPPED;
  int best = -1;            // argmin sample
  double position = 0;      // px from the projection of the range's smallest inverse depth
  double idepth = 0, var = 0;
  double best_ssd = 0;
  double runner_up = 1e300;  // smallest SSD of any other sample (tie detection in tests)
  // The same of the coarse pass (a pixel without prior on a long line; otherwise infinite).
  double coarse_best_ssd = 0, coarse_runner_up = 1e300;
  int steps = 0;
};

struct SearchInputs {
  const std::vector<float>* key_intensity;  // packed over cameras
  const std::vector<float>* key_gradient;   // gx, gy interleaved
  const std::vector<float>* frame_intensity;
  const std::vector<gpu::DepthState>* state;
  const std::vector<gpu::DepthCamera>* cams;
  const std::vector<gpu::DepthPair>* pairs;
};

// One result per (pair, keyframe pixel), laid out like the kernel's observations.
std::vector<SearchResult> depth_search(const SearchInputs& in, const gpu::DepthSearchParams& p);

// The brightness fit of depth_brightness.comp for each of in.pairs (their gain and bias as the
// host sets them before the fit, kept where nothing is fitted): frame = gain * keyframe + bias.
struct Brightness {
  double gain = 1, bias = 0;
  bool from_correspondences = false;  // else the moments (or none)
};
std::vector<Brightness> depth_brightness(const SearchInputs& in,
                                         const gpu::DepthBrightnessParams& p);

// Fusion of eqs. 14-16 for one pixel: prior (valid or not) and the pixel's observations of
// every pair of its camera, in pair order.
gpu::DepthState depth_fuse_pixel(gpu::DepthState prior, const std::vector<gpu::DepthObs>& obs,
                                 const gpu::DepthFuseParams& p);

// The whole fusion kernel.
std::vector<gpu::DepthState> depth_fuse(const std::vector<gpu::DepthState>& state,
                                        const std::vector<gpu::DepthCamera>& cams,
                                        const std::vector<gpu::DepthPair>& pairs,
                                        const std::vector<gpu::DepthObs>& obs,
                                        const gpu::DepthFuseParams& p);

std::vector<gpu::DepthState> depth_regularise(const std::vector<gpu::DepthState>& state,
                                              const std::vector<gpu::DepthCamera>& cams,
                                              const gpu::DepthRegulariseParams& p);

}  // namespace flexvo::reference
