// Buffer and push-constant layouts of stereo_match.comp (the first-frame calibration's patch
// matcher), shared by GLSL and C++. Only 32-bit scalars; vo/first_frame_calibration.cpp
// static_asserts the sizes.
#ifndef FLEXVO_STEREO_MATCH_LAYOUTS_H
#define FLEXVO_STEREO_MATCH_LAYOUTS_H

#include "layouts.h"

#ifdef __cplusplus
namespace flexvo::gpu {
#endif

#define STEREO_MATCH_KEY 0     // camera i, level 0 intensities
#define STEREO_MATCH_OTHER 1   // camera j, level 0 intensities
#define STEREO_MATCH_OUT 2     // one StereoMatchCell per cell
#define STEREO_MATCH_BINDINGS 3

// The matcher's constants: 7x7 patches, a band of +-12 px across the epipolar line, one
// candidate per cell of STEREO_MATCH_CELL px (halved on small images: stereo_match_cell in
// vo/first_frame_calibration.h), a patch kept at ZNCC >= 0.9 with the runner-up 0.02 below.
#define STEREO_MATCH_RADIUS 3
#define STEREO_MATCH_BAND 12
#define STEREO_MATCH_CELL 16

// One cell's result. valid == 0: no distinct match (untextured cell, no candidate, ambiguous).
struct StereoMatchCell {
  int valid;
  float key_x, key_y;      // the patch centre in camera i (an integer pixel)
  float other_x, other_y;  // its sub-pixel match in camera j
  float zncc;              // the best ZNCC
  float runner_up;         // the best ZNCC away from it (more than 2 px along or across)
  float pad;
};

struct StereoMatchParams {
  PackedPose other_from_key;  // camera j from camera i
  float key_fx, key_fy, key_cx, key_cy;
  float other_fx, other_fy, other_cx, other_cy;
  uint key_width, key_height;
  uint other_width, other_height;
  uint cells_x, cells_y;  // cells of camera i, row-major in the output
  int max_along;          // the search runs from -2 to max_along px along the line
  uint out_offset;        // the first cell's index in the output
  uint cell;              // the cells' size in px
};

#ifdef __cplusplus
}  // namespace flexvo::gpu
#endif

#endif
