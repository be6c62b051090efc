// Which (keyframe camera, frame camera) pairs take part in tracking (f_t), mapping (f_md) and
// static stereo (f_ms). Presets after Fig. 6 of the paper:
//   L2L     camera 0 to camera 0                      (static: none)
//   intra   every camera to itself                    (static: none)
//   all     every camera to every camera ("LR2LR")    (static: none)
//   X+S     as X, plus static stereo between every ordered pair of distinct cameras.
// Explicit lists: "0-0,0-1,1-1" (keyframe camera - frame camera), optionally "+S".
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "rigs/rig.h"

namespace flexvo {

struct CameraPair {
  int key_cam = 0;    // camera of the keyframe (ci)
  int frame_cam = 0;  // camera of the new frame (cj)
  bool operator==(const CameraPair&) const = default;
};

struct PairConfig {
  std::vector<CameraPair> dynamic_pairs;  // tracking / mapping between keyframe and frame
  std::vector<CameraPair> static_pairs;   // same-frame stereo (key_cam != frame_cam)
  std::string description;                // the spec it came from
};

// Parses a preset name or explicit list for a rig of `num_cameras`. Throws flexvo::Error
// naming `field` (e.g. "tracking_pairs") for unknown presets or cameras that do not exist.
PairConfig parse_pairs(const std::string& spec, int num_cameras, const std::string& field);

// The depth observation records the mapper holds for `pairs` (its largest buffer): one per
// keyframe-camera pixel of each pair, for the larger of the dynamic and the static set (a
// search covers one set at a time).
uint64_t depth_observation_records(const Rig& rig, const PairConfig& pairs);

// "0-0,0-1" form.
std::string format_pairs(const std::vector<CameraPair>& pairs);

}  // namespace flexvo
