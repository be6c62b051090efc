// `flexvo synth`: renders a synthetic flexible-rig sequence with exact ground truth.
#include <cstdio>
#include <iostream>
#include <optional>
#include <regex>

#include "runtime/error.h"
#include "tools/commands.h"
#include "vo/synth/synth.h"

namespace flexvo::cli {
namespace {

struct SynthArgs {
  bool list = false;
  std::string out;
  std::string preset = "paper-720p";
  std::optional<int> frames;
  uint64_t seed = 1;
  std::string size;
  std::optional<double> flex_deg;
  std::string flex_model;
  std::optional<double> speed, fps;
  double noise = 0, exposure = 0, vignette = 0;
  bool no_depth = false;
  int threads = 0;
  bool quiet = false;
};

void run_synth(const SynthArgs& a) {
  if (a.list) {
    for (const auto& p : synth::list_presets())
      std::cout << p.name << "\n    " << p.description << "\n";
    return;
  }
  if (a.out.empty())
    throw Error("--out: required (the folder to write the sequence to), unless --list");
  synth::SynthOptions o;
  o.preset = a.preset;
  o.frames = a.frames;  // make_plan refuses 0 and negative counts
  o.seed = a.seed;
  if (!a.size.empty()) {
    std::smatch m;
    if (!std::regex_match(a.size, m, std::regex(R"((\d{1,6})x(\d{1,6}))")))
      throw Error("--size: expected WxH (e.g. 640x360), found '" + a.size + "'");
    o.width = std::stoi(m[1]);
    o.height = std::stoi(m[2]);
  }
  o.flex_deg = a.flex_deg;
  o.speed = a.speed;
  o.fps = a.fps;
  if (!a.flex_model.empty()) o.flex_model = a.flex_model;
  o.noise_sigma = a.noise;
  o.exposure = a.exposure;
  o.vignette = a.vignette;
  o.write_depth = !a.no_depth;
  o.threads = a.threads;
  if (!a.quiet) {
    o.progress = [](int done, int total, double seconds) {
      const double left = done > 0 ? seconds * (total - done) / done : 0;
      std::fprintf(stderr, "synth: frame %d/%d (%.0f%%), %.1f s elapsed, about %.0f s left\n", done,
                   total, 100.0 * done / total, seconds, left);
    };
  }
  const synth::SynthPlan plan = synth::make_plan(o);
  if (!a.quiet) {
    std::fprintf(
        stderr,
        "synth: preset %s, %d frames at %g Hz, %d cameras %dx%d, rig model %s, flex %.3g deg, "
        "seed %llu\n",
        plan.preset.c_str(), plan.frames, plan.fps, plan.rig.num_cameras(),
        plan.rig.cameras[0].width, plan.rig.cameras[0].height, plan.rig_model.c_str(),
        plan.flex_deg,
        static_cast<unsigned long long>(o.seed));
  }
  const synth::SynthResult r = synth::write_sequence(o, a.out);
  std::fprintf(stderr, "synth: wrote %d frames x %d cameras to %s in %.1f s\n", r.frames, r.cameras,
               a.out.c_str(), r.seconds);
}

}  // namespace

void register_synth(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Render a synthetic flexible-rig sequence with exact ground truth");
  cmd->add_flag("--list", args->list, "List the presets and exit");
  cmd->add_option("--out", args->out, "Output folder (required unless --list)");
  cmd->add_option("--preset", args->preset, "Preset (see --list)")->capture_default_str();
  cmd->add_option("--frames", args->frames, "Number of frames (default: the preset's)");
  cmd->add_option("--seed", args->seed, "Random seed: the same seed gives identical files")
      ->capture_default_str();
  cmd->add_option("--size", args->size, "Image size WxH of every camera (field of view kept)");
  cmd->add_option("--flex-deg", args->flex_deg,
                  "Flex amplitude in degrees (sinusoids, and deflection per g); 0 = rigid");
  cmd->add_option("--flex-model", args->flex_model,
                  "Flex parameterisation: stereo3 (symmetric), free_rotation (asymmetric), rigid");
  cmd->add_option("--speed", args->speed,
                  "Driving speed in m/s along a street preset's path (default: the preset's)");
  cmd->add_option("--fps", args->fps,
                  "Frame rate in Hz (default: the preset's); motion per frame = speed / fps");
  cmd->add_option("--noise", args->noise, "Gaussian image noise sigma (intensity units)");
  cmd->add_option("--exposure", args->exposure, "Relative amplitude of per-camera gain changes");
  cmd->add_option("--vignette", args->vignette,
                  "Vignetting: intensity loss at the corners (fraction)");
  cmd->add_flag("--no-depth", args->no_depth, "Do not write ground-truth depth maps");
  cmd->add_option("--threads", args->threads, "Render threads (default: all cores)");
  cmd->add_flag("--quiet", args->quiet, "No progress output");
  cmd->callback([args]() { run_synth(*args); });
}

}  // namespace flexvo::cli
