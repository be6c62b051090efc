// Buffer and push-constant layouts of the tracking kernels (track_*.comp), shared by GLSL and
// C++ (vo/tracker*). Only 32-bit scalars, so std430 and the C++ layout agree without padding.
#ifndef FLEXVO_TRACK_LAYOUTS_H
#define FLEXVO_TRACK_LAYOUTS_H

#ifdef __cplusplus
#include <cstdint>
namespace flexvo::gpu {
using uint = std::uint32_t;
#endif

// Per-point sums reduced by the tracking kernels. Pose-only layout (29 floats, as the runtime's
// reduce29): [0,21) upper triangle of J^T W J row by row (J the 6-vector d r / d xi of the left
// perturbation of camj_from_cami, [v; w]); [21,27) J^T W r; 27 sum of 2 rho_huber(r) (= W r^2
// for inliers, 2k|r| - k^2 beyond the Huber threshold k: twice the robust energy); 28 count of
// valid points. The brightness layout appends 17 floats for the affine model
// r = I_j(warp) - (a I_i + b) with J_ab = (-I_i, -1): [29,41) J^T W J_ab (6 x 2, row-major),
// [41,44) upper triangle of J_ab^T W J_ab (aa, ab, bb), [44,46) J_ab^T W r.
#define TRACK_WIDTH_POSE 29
#define TRACK_WIDTH_BRIGHT 46

// Per-point debug record (parity tests only): r, W, valid, u, v (warped pixel in frame camera
// j), inverse depth in camera j, J[0..5].
#define TRACK_DEBUG_WIDTH 12

// One enabled camera pair (keyframe camera ci, frame camera cj) at one pyramid level.
struct TrackPair {
  // camj_from_cami: rotation row-major, then translation (metres).
  float r00, r01, r02, r10, r11, r12, r20, r21, r22;
  float t0, t1, t2;
  float fx, fy, cx, cy;  // frame camera j at this level
  float gain, bias;      // affine brightness a, b of this pair (1, 0 when not estimated)
  uint width, height;    // frame camera j image size at this level
  uint image_offset;     // first pixel of (cj, level) in the concatenated frame buffers
  uint point_offset;     // first point of (ci, level) in the keyframe point buffer
  uint point_count;
  uint partial_offset;   // first per-workgroup partial (in records) of this pair
  uint debug_offset;     // first debug record of this pair (when debug output is on)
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
