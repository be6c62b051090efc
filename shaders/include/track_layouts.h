// Buffer and push-constant layouts of the tracking kernels (track_*.comp), shared by GLSL and
// C++ (vo/tracker*). Only 32-bit scalars, so std430 and the C++ layout agree without padding.
#ifndef FLEXVO_TRACK_LAYOUTS_H
#define FLEXVO_TRACK_LAYOUTS_H

#include "layouts.h"

#ifdef __cplusplus
namespace flexvo::gpu {
#endif

// Binding indices (see layouts.h). track_residual.comp:
#define TRACK_RESIDUAL_POINTS 0
#define TRACK_RESIDUAL_INTENSITY 1
#define TRACK_RESIDUAL_GRADIENT 2
#define TRACK_RESIDUAL_PAIRS 3
#define TRACK_RESIDUAL_PARTIALS 4
#define TRACK_RESIDUAL_DEBUG 5
#define TRACK_RESIDUAL_POINT_VAR 6
#define TRACK_RESIDUAL_BINDINGS 7
// track_reduce.comp:
#define TRACK_REDUCE_PAIRS 0
#define TRACK_REDUCE_PARTIALS 1
#define TRACK_REDUCE_SUMS 2
#define TRACK_REDUCE_BINDINGS 3

// Per-point sums reduced by the tracking kernels, as offsets into one record. Pose-only layout
// (TRACK_WIDTH_POSE floats, as the runtime's reduce29), J the 6-vector d r / d xi of the left
// perturbation of camj_from_cami, [v; w]:
#define TRACK_SUM_H 0        // 21: upper triangle of J^T W J, row by row
#define TRACK_SUM_G 21       // 6: J^T W r
#define TRACK_SUM_ENERGY 27  // sum of 2 rho_huber(r) (= W r^2 for inliers, 2k|r| - k^2 beyond
                             // the Huber threshold k: twice the robust energy)
#define TRACK_SUM_COUNT 28   // valid points
#define TRACK_WIDTH_POSE 29
// The brightness layout appends the affine model r = I_j(warp) - (a I_i + b) with
// J_ab = (-I_i, -1):
#define TRACK_SUM_H_POSE_AB 29  // 12: J^T W J_ab (6 x 2, row-major)
#define TRACK_SUM_H_AB 41       // 3: upper triangle of J_ab^T W J_ab (aa, ab, bb)
#define TRACK_SUM_G_AB 44       // 2: J_ab^T W r
#define TRACK_WIDTH_BRIGHT 46

// Per-point debug record (parity tests only): r, W (Huber times depth-variance weight), valid,
// u, v (warped pixel in frame camera j), inverse depth in camera j, J[0..5].
#define TRACK_DEBUG_WIDTH 12

// One enabled camera pair (keyframe camera ci, frame camera cj) at one pyramid level.
struct TrackPair {
  PackedPose camj_from_cami;  // metres
  float fx, fy, cx, cy;  // frame camera j at this level
  float gain, bias;      // affine brightness a, b of this pair (1, 0 when not estimated)
  uint width, height;    // frame camera j image size at this level
  uint image_offset;     // first pixel of (cj, level) in the concatenated frame buffers
  uint point_offset;     // first point of (ci, level) in the keyframe point buffer
  uint point_count;
  uint partial_offset;   // first per-workgroup partial (in records) of this pair
  uint debug_offset;     // first debug record of this pair (when debug output is on)
  // Photometric variance sigma_I^2 of one residual (intensity units^2) for the weighting by
  // depth variance: W *= sigma_I^2 / (sigma_I^2 + (d r / d idepth)^2 var), the Huber weight
  // taken of the raw residual. 0: this pair is not weighted by depth variance.
  float noise_var;
};

// track_residual*.comp push constants. Grid: x = point block of a pair, y = pair.
struct TrackResidualParams {
  uint num_pairs;
  uint points_per_invocation;
  float huber_threshold;  // k in intensity units
  uint write_debug;       // 1: write per-point debug records
};

// track_reduce*.comp: one workgroup per pair sums that pair's partials.
struct TrackReduceParams {
  uint num_pairs;
  uint points_per_group;  // points covered by one residual workgroup
};

#ifdef __cplusplus
}  // namespace flexvo::gpu
#endif
#endif
