// `flexvo synth`: renders a synthetic flexible-rig sequence with exact ground truth (poses,
// rig parameters, cam_from_rig per frame, inverse depth per pixel) in the layout described in
// vo/synth/SYNTH_LAYOUT.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rigs/rig.h"

namespace flexvo::synth {

struct SynthOptions {
  std::string preset = "paper-720p";
  std::optional<int> frames;  // default: the preset's
  uint64_t seed = 1;
  std::optional<int> width, height;       // --size WxH: every camera, field of view kept
  std::optional<double> flex_deg;         // flex amplitude and deflection per g (degrees)
  std::optional<std::string> flex_model;  // "stereo3" (symmetric) or "free_rotation"
  std::optional<double> speed;            // --speed: m/s along a street preset's path
  std::optional<double> fps;              // --fps: frame rate (the path is kept in seconds)
  double noise_sigma = 0;                 // Gaussian image noise, intensity units
  double exposure = 0;                    // relative amplitude of per-camera gain changes
  double vignette = 0;                    // intensity falls by this fraction at the corners
  bool write_depth = true;
  int threads = 0;  // <= 0: all cores
  // Called about every 2 seconds and at the end with (frames done, frames total, seconds).
  std::function<void(int, int, double)> progress;
};

struct PresetInfo {
  std::string name;
  std::string description;
};
std::vector<PresetInfo> list_presets();

// A preset with the overrides applied: what will be rendered.
struct SynthPlan {
  std::string preset;
  Rig rig;
  std::string rig_model;  // parameterisation of the ground-truth rig parameters
  int frames = 0;
  double fps = 0;
  double speed = 0;  // m/s; 0 for the room loops (their speed follows from the loop)
  double hfov_deg = 0;
  double flex_deg = 0, flex_deg_per_g = 0;
  bool kitti_calib = false;
};
// Throws flexvo::Error naming the option for unknown presets and out-of-range overrides.
SynthPlan make_plan(const SynthOptions& options);

struct SynthResult {
  int frames = 0;
  int cameras = 0;
  double seconds = 0;
};
// Renders and writes the sequence into `out` (created if missing). dataset.yaml is written
// last: a folder without it is an interrupted render.
SynthResult write_sequence(const SynthOptions& options, const std::filesystem::path& out);

}  // namespace flexvo::synth
