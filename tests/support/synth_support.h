// Synthetic sequences rendered into test folders, for the tests that link flexvo_synth
// (flexvo_test_vo). Header-only: test_support itself does not depend on vo/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "support/test_support.h"
#include "vo/synth/synth.h"

namespace flexvo::test {

// The options of `frames` frames of `preset` at w x h with `seed` (depth maps written).
inline synth::SynthOptions synth_options(const std::string& preset, int frames, int w, int h,
                                         uint64_t seed = 1) {
  synth::SynthOptions o;
  o.preset = preset;
  o.frames = frames;
  o.width = w;
  o.height = h;
  o.seed = seed;
  return o;
}

// The sequence of `o`, written to temp_dir(name).
inline std::filesystem::path render_synth(const std::string& name, const synth::SynthOptions& o) {
  const auto dir = temp_dir(name);
  synth::write_sequence(o, dir);
  return dir;
}

// The same without depth maps (what the odometry tests read).
inline std::filesystem::path render_synth(const std::string& name, const std::string& preset,
                                          int frames, int w, int h, uint64_t seed = 1) {
  synth::SynthOptions o = synth_options(preset, frames, w, h, seed);
  o.write_depth = false;
  return render_synth(name, o);
}

}  // namespace flexvo::test
