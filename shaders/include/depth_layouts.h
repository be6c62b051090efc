// Buffer and push-constant layouts of the depth kernels (depth_*.comp), shared by GLSL and C++.
// 32-bit scalars (DepthObs's last word is two 16-bit halves on the host, one uint in GLSL), so
// std430 and the C++ layout agree; vo/mapper.cpp static_asserts sizes.
#ifndef FLEXVO_DEPTH_LAYOUTS_H
#define FLEXVO_DEPTH_LAYOUTS_H

#include "layouts.h"

#ifdef __cplusplus
namespace flexvo::gpu {
#endif

// Binding indices (see layouts.h). depth_search.comp (both kernels, depth_search_select and
// depth_search):
#define DEPTH_SEARCH_KEY_INTENSITY 0
#define DEPTH_SEARCH_KEY_GRADIENT 1
#define DEPTH_SEARCH_FRAME_INTENSITY 2
#define DEPTH_SEARCH_STATES 3
#define DEPTH_SEARCH_CAMERAS 4
#define DEPTH_SEARCH_PAIRS 5
#define DEPTH_SEARCH_OBSERVATIONS 6
#define DEPTH_SEARCH_COUNTERS 7
#define DEPTH_SEARCH_LISTS 8
#define DEPTH_SEARCH_ITEMS 9
#define DEPTH_SEARCH_BINDINGS 10
// The search kernel's workgroup (1D, over a list), and the lists buffer's header: the indirect
// dispatch sizes (x, y, z) of the list with prior and the list without, then two pad words;
// each pair's two list lengths follow it.
#define FLEXVO_SEARCH_GROUP 64
#define FLEXVO_SEARCH_LIST_HEADER 8
// The lists' indirect dispatches lay their workgroups out in rows of this many along x, as many
// rows along y as the list needs, so that a list of any length stays within the 65535
// workgroups per dimension that Vulkan guarantees: list item
// (y * FLEXVO_SEARCH_ROW_GROUPS + x) * FLEXVO_SEARCH_GROUP + local x. A list of at most
// FLEXVO_SEARCH_ROW_GROUPS workgroups is one row; in a longer one at most a row's worth of
// invocations past the list's end return at once.
#define FLEXVO_SEARCH_ROW_GROUPS 1024
// depth_regularise.comp: rows of one column per invocation (its dispatch covers height / this).
#define FLEXVO_REGULARISE_ROWS 16
// depth_pack_rows.comp: row pairs of the intensities, FLEXVO_PACK_ROWS rows per invocation.
#define DEPTH_PACK_INTENSITY 0
#define DEPTH_PACK_ROW_PAIRS 1
#define DEPTH_PACK_BINDINGS 2
#define FLEXVO_PACK_ROWS 16
// depth_fuse.comp:
#define DEPTH_FUSE_STATES 0
#define DEPTH_FUSE_CAMERAS 1
#define DEPTH_FUSE_PAIRS 2
#define DEPTH_FUSE_OBSERVATIONS 3
// depth_fuse_listed also binds the search's lists and items:
#define DEPTH_FUSE_LISTS 4
#define DEPTH_FUSE_ITEMS 5
#define DEPTH_FUSE_BINDINGS 4
#define DEPTH_FUSE_LISTED_BINDINGS 6
// depth_regularise.comp:
#define DEPTH_REGULARISE_STATES_IN 0
#define DEPTH_REGULARISE_STATES_OUT 1
#define DEPTH_REGULARISE_CAMERAS 2
#define DEPTH_REGULARISE_BINDINGS 3
// depth_propagate_zbuf.comp binds the first two, depth_propagate_write.comp all three:
#define DEPTH_PROPAGATE_STATES_OLD 0
#define DEPTH_PROPAGATE_ZBUF 1
#define DEPTH_PROPAGATE_STATES_NEW 2
#define DEPTH_PROPAGATE_ZBUF_BINDINGS 2
#define DEPTH_PROPAGATE_WRITE_BINDINGS 3

// Keyframe depth state of one pixel (LSD-SLAM's hypothesis). validity == 0: no estimate.
struct DepthState {
  float idepth;    // 1/z in 1/m
  float var;       // variance of idepth
  int validity;    // grows with every fused observation (capped), 0 = invalid
  int blacklist;   // failed/outlier observations; the search skips pixels above the limit
};

// One observation of one keyframe pixel from one pair (output of depth_search): 16 bytes, the
// status and the best sample sharing the last word (status in its low half, best in its high
// half, both signed 16-bit: best < mapper.max_search_steps <= 32767). The kernels hold them as
// uvec4 words and decode them into the GLSL struct below (depth_obs / depth_obs_bits,
// depth_common.glsl): one load or store per observation (docs/decisions.md, "States as one
// word").
#ifdef __cplusplus
struct DepthObs {
  float idepth;
  float var;
  float position_px;  // subpixel match along the line, px from the projection of the range's
                      // smallest inverse depth
  int16_t status;     // FLEXVO_OBS_* below
  int16_t best;       // argmin sample along the clipped segment (-1: none)
};
#else
struct DepthObs {
  float idepth;
  float var;
  float position_px;
  int status;
  int best;
};
#endif

#define FLEXVO_OBS_OK 0
#define FLEXVO_OBS_SKIPPED 1      // no search: low gradient, blacklisted, no baseline
#define FLEXVO_OBS_OUT_OF_IMAGE 2 // the search segment left the frame image
#define FLEXVO_OBS_AMBIGUOUS 3    // second best minimum too close to the best
#define FLEXVO_OBS_BAD_MATCH 4    // best SSD above the limit, or best at an end of the segment

// Work counters of one pair of a depth_search dispatch (atomics; zeroed before each search).
// ssd_terms counts window samples compared (steps * window) as a 64-bit value lo + 2^32 hi.
struct DepthSearchCounters {
  uint searched;      // pixels whose line was searched
  uint ssd_terms_lo;
  uint ssd_terms_hi;
  uint pad;
};

// A camera of the rig: where its pixels live in the packed per-rig buffers.
struct DepthCamera {
  uint width;
  uint height;
  uint offset;   // first pixel in the packed buffers
  uint offset1;  // first pixel of its pyramid level 1 (floor(w/2) x floor(h/2), at least 1)
                 // in the packed level-1 buffers
};

// A (keyframe camera i, frame camera j) pair: camj_from_cami and both pinhole intrinsics.
struct DepthPair {
  PackedPose camj_from_cami;
  float fxi, fyi, cxi, cyi;                           // keyframe camera
  float fxj, fyj, cxj, cyj;                           // frame camera
  uint key_cam;
  uint frame_cam;
  uint obs_offset;  // first DepthObs of this pair (one per keyframe-camera pixel)
  // Affine brightness of the pair, frame = gain * keyframe + bias (intensity units): the
  // search compares the keyframe's samples so transformed. depth_brightness.comp fits it on the
  // device before the search (mapper.fit_brightness); 1 and 0 otherwise.
  float gain;
  float bias;
  uint pad, pad1, pad2;  // 112 bytes: seven uvec4 words (depth_pair, depth_common.glsl)
};

// depth_search.comp: one invocation per (pixel, pair) in depth_search_select, per listed pixel
// in depth_search.
struct DepthSearchParams {
  uint num_pairs;
  uint max_width;        // largest keyframe camera (grid size)
  uint max_height;
  uint max_steps;        // longest search segment in 1-px steps
  float min_idepth;      // full search range for pixels without prior
  float max_idepth;
  float prior_sigmas;    // prior range: idepth +- prior_sigmas * sigma
  float min_epl_grad;    // |gradient . epipolar direction| needed, intensity / px
  float noise_var;       // image noise variance (intensity^2)
  float pose_var_px;     // geometric (pose) error variance along the gradient, px^2
  float max_ssd;         // best 5-sample SSD above this: reject
  float ambiguity;       // second best < ambiguity * best (not adjacent): reject
  float min_search_px;   // prior ranges shorter than this are widened to it
  int max_blacklist;     // pixels with blacklist > this are skipped
  float min_scale;       // line scale between the images (frame px per keyframe px) outside
  float max_scale;       //   [min_scale, max_scale]: too distorted to match, skipped
  int init_half_window;  // pixels without prior: window of 2 * this + 1 samples (prior: 5)
  int coarse_min_steps;  // lines of a pixel without prior this long: coarse to fine (0: never)
  uint list;             // depth_search: the list searched (0: pixels with prior, 1: without)
  float min_epl_grad_new;  // the same for a pixel without prior (a whole-range search)
  int max_blacklist_new;   // a pixel without prior with blacklist > this is skipped
  // The brightness probe of a map's first static stereo (Mapper::initialise): 1 compares
  // zero-mean windows (the SSD less n times the squared mean difference: blind to an offset
  // and nearly so to a gain), and sample_stride > 1 searches only the pixels the brightness fit
  // samples (x and y = stride / 2 modulo stride; the select pass runs over those alone and
  // writes no observation of the others). 0 and 0 otherwise.
  uint zero_mean;
  uint sample_stride;
};

#define FLEXVO_MAX_HALF_WINDOW 6

// depth_brightness.comp (depth_brightness_sums): one invocation per sampled keyframe row
// (every `stride`-th pixel in x and y) and pair, each writing FLEXVO_BRIGHTNESS_SUMS partial
// sums. depth_brightness_solve: one invocation per pair adds a pair's partials and writes its
// gain and bias into DepthPair.
#define DEPTH_BRIGHTNESS_KEY_INTENSITY 0
#define DEPTH_BRIGHTNESS_KEY_GRADIENT 1
#define DEPTH_BRIGHTNESS_FRAME_INTENSITY 2
#define DEPTH_BRIGHTNESS_STATES 3
#define DEPTH_BRIGHTNESS_CAMERAS 4
#define DEPTH_BRIGHTNESS_PAIRS 5
#define DEPTH_BRIGHTNESS_PARTIALS 6
#define DEPTH_BRIGHTNESS_BINDINGS 7
#define FLEXVO_BRIGHTNESS_GROUP 64
// Partial sums per row, intensities centred at 128 (x keyframe, y frame): the moments of
// both images at the sampled pixels (n, Sx, Sxx, Sy, Syy), then the weighted correspondences
// at the keyframe's inverse depth (Sw, Swx, Swy, Swxx, Swyy, Swxy, n).
#define FLEXVO_BRIGHTNESS_SUMS 12
// The correspondences' keyframe sample lies this far from the pixel in x and y (bilinear): the
// frame's samples are bilinear at arbitrary fractions, whose smoothing of fine texture a
// pixel's own value lacks (a slope 3% low on a test scene of equal brightness); at a fraction
// a, (1 - a)^2 + a^2 = 2/3, the mean over uniform fractions (a = (1 - sqrt(1/3)) / 2).
#define FLEXVO_BRIGHTNESS_OFFSET 0.2113

struct DepthBrightnessParams {
  uint num_pairs;
  uint stride;          // every stride-th keyframe pixel in x and y is sampled
  uint grid_height;     // sampled rows of the largest keyframe camera (one partial each)
  float grad_var;       // correspondence weight 1 / (1 + |g|^2 / grad_var)
  uint min_samples;     // fewer correspondences (moments) than this: not fitted from them
  float min_gain;       // a fitted gain outside [min_gain, max_gain] is not taken
  float max_gain;
  uint use_moments;     // 1: without enough correspondences, the moments (else the pair keeps
                        //   the gain and bias the host gave it)
  uint pass;            // 0: the reduced major axis; 1: least squares of the correspondences
  float inlier_k;       //   within inlier_k of pass 0's line (Tukey's weights), intensity units
  uint pad0;
  uint pad1;
};

// depth_fuse.comp: one invocation per (pixel, keyframe camera).
struct DepthFuseParams {
  uint num_pairs;
  uint num_cams;
  uint max_width;
  uint max_height;
  float outlier_sigmas;  // observation farther than this (combined sigma) from the prior
  float fail_var_factor; // prior variance grows by this per outlier
  float max_var;         // variance above this: invalid
  int max_validity;
  int max_blacklist;     // a prior with blacklist above this is dropped
  // Correlation of repeated observations: an update leaves the variance no smaller than this
  // times its most certain observation's (0: independent observations, no floor).
  float obs_correlation;
  uint list;  // depth_fuse_listed: the list (0: pixels with prior, 1: without)
  uint pad2;
};

// depth_regularise.comp: one invocation per (pixel, camera), state_in -> state_out.
struct DepthRegulariseParams {
  uint num_cams;
  uint max_width;
  uint max_height;
  int radius;           // window half size
  float agree_sigmas;   // neighbours within this (combined sigma) take part in smoothing
  int min_support;      // fewer agreeing neighbours: removed as isolated
  int fill_min;         // invalid pixel with at least this many valid neighbours: filled
  uint smoothing;       // 0: no smoothing (removal and filling only)
};

// depth_pack_rows.comp: one camera's pyramid level, from its pyramid to the mapper's buffer.
struct DepthPackParams {
  uint src_offset;  // first pixel of the level in the camera's pyramid
  uint dst_offset;  // DepthCamera.offset or .offset1
  uint width;
  uint height;
};

// depth_propagate_*.comp: forward warp of one camera's state to the new keyframe.
struct DepthPropagateParams {
  PackedPose camnew_from_camold;
  float fx, fy, cx, cy;
  uint width;
  uint height;
  uint offset;           // the camera's first pixel in the packed buffers
  float rel_sigma;       // prediction noise: sigma += rel_sigma * idepth
  float occlusion_margin;  // a 3x3 neighbour nearer by this fraction: occluded
  uint pad0;
  uint pad1;
  uint pad2;
};

#ifdef __cplusplus
}  // namespace flexvo::gpu
#endif
#endif
