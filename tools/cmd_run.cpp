// `flexvo run`: the odometry over a dataset, with progress, Ctrl-C handling and every output
// (trajectories, rig parameters, per-frame stats, keyframe depth, point cloud, summary).
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "rigs/se3.h"
#include "runtime/error.h"
#include "tools/bench_util.h"
#include "tools/commands.h"
#include "tools/run_outputs.h"
#include "vo/dataset.h"
#include "vo/odometry.h"
#include "vo/pfm.h"
#include "vo/trajectory_io.h"

namespace flexvo::cli {
namespace {

// The one process-wide flag: a signal handler can reach nothing else.
volatile std::sig_atomic_t g_interrupted = 0;
void on_sigint(int) { g_interrupted = 1; }

struct RunOptions {
  std::string dataset;
  std::string out;
  std::string format = "auto";
  std::string config;
  std::string pairs;
  std::string rig_model;
  std::string frames;
  std::vector<std::string> sets;
  bool oracle_depth = false;
  bool oracle_poses = false;
  std::string rig_params = "true";
  bool quiet = false;
};

std::pair<size_t, size_t> parse_range(const std::string& spec, size_t n) {
  if (spec.empty()) return {0, n};
  const auto colon = spec.find(':');
  auto num = [&](const std::string& t, size_t def) -> size_t {
    if (t.empty()) return def;
    size_t used = 0;
    long long v = -1;
    try {
      v = std::stoll(t, &used);
    } catch (...) {
    }
    if (used != t.size() || v < 0)
      throw Error("--frames: expected A:B with non-negative frame indices, found '" + spec + "'");
    return size_t(v);
  };
  if (colon == std::string::npos)
    throw Error("--frames: expected A:B (B exclusive, either may be empty), found '" + spec + "'");
  const size_t a = num(spec.substr(0, colon), 0);
  const size_t b = std::min(num(spec.substr(colon + 1), n), n);
  if (a >= b)
    throw Error("--frames: range '" + spec + "' selects no frame of the " + std::to_string(n) +
                " in the dataset");
  return {a, b};
}

void run(const RunOptions& o) {
  if (o.oracle_depth && o.oracle_poses)
    throw Error("--oracle-depth and --oracle-poses exclude each other");
  if (o.rig_params != "true" && o.rig_params != "rest")
    throw Error("--rig-params: expected true or rest, found '" + o.rig_params + "'");
  DatasetOptions dopt;
  auto dataset = open_dataset(o.dataset, parse_dataset_format(o.format), dopt);
  const Rig& rig = dataset->rig();

  OdometryOptions options = o.config.empty() ? OdometryOptions{} : OdometryOptions::from_yaml(o.config);
  if (!o.pairs.empty()) {
    options.pairs = o.pairs;
    options.tracking_pairs.clear();
    options.mapping_pairs.clear();
  }
  if (!o.rig_model.empty()) options.set("rig_model", o.rig_model, "--rig-model");
  for (const auto& kv : o.sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw Error("--set: expected key=value, found '" + kv + "'");
    options.set(kv.substr(0, eq), kv.substr(eq + 1), "--set");
  }
  if ((o.oracle_depth || o.oracle_poses) && dataset->format() != DatasetFormat::kSynth &&
      !(o.oracle_poses && dataset->has_gt_poses()))
    throw Error(o.dataset + ": oracle runs need ground truth (a synthetic dataset from flexvo synth)");
  if (o.oracle_depth && !dataset->has_gt_depth())
    throw Error(o.dataset + ": --oracle-depth needs ground-truth depth");
  if (o.oracle_poses && !dataset->has_gt_poses())
    throw Error(o.dataset + ": --oracle-poses needs ground-truth poses");
  if (options.rig_model == "auto" && o.oracle_poses && o.rig_params == "true" &&
      dataset->has_gt_rig_params())
    options.rig_model = dataset->gt_rig_model();
  options.validate(o.config.empty() ? "options" : o.config);

  const auto [first, last] = parse_range(o.frames, dataset->size());
  RunWriter writer(o.out, rig);  // checks the folder is writable before any work

  vk::Context ctx(vk::ContextOptions::from_env());
  if (!o.quiet) {
    std::cerr << "flexvo run: " << dataset_format_name(dataset->format()) << " dataset " << o.dataset
              << ", " << rig.num_cameras() << " camera(s), frames " << first << ".." << last - 1
              << ", device " << ctx.info().name << "\n";
    std::cerr << "options as used:\n";
    std::ostringstream ss;
    options.print(ss);
    std::istringstream in(ss.str());
    for (std::string line; std::getline(in, line);) std::cerr << "  " << line << "\n";
  }
  writer.set_device(ctx.info().name);
  Odometry odo(ctx, rig, options, &writer);
  writer.set_rig(odo.pinhole_rig());
  writer.set_param_names(odo.rig_model().param_names());
  writer.set_rig_model(odo.rig_model().name());

  // The estimate starts at the ground truth's first pose where there is one.
  const Eigen::Isometry3d world_from_start =
      dataset->has_gt_poses() ? dataset->gt_world_from_rig(first) : Eigen::Isometry3d::Identity();
  writer.set_world_from_start(world_from_start);

  g_interrupted = 0;
  auto previous = std::signal(SIGINT, on_sigint);
  Progress progress(last - first, isatty(STDERR_FILENO) && !o.quiet, o.quiet);
  size_t done = 0;
  try {
    for (size_t i = first; i < last && !g_interrupted; ++i) {
      FrameBundle bundle = dataset->frame(i);
      FrameOracle oracle;
      const FrameOracle* use = nullptr;
      if (o.oracle_depth) {
        for (int c = 0; c < rig.num_cameras(); ++c) oracle.inverse_depth.push_back(dataset->gt_inverse_depth(i, c));
        use = &oracle;
      }
      if (o.oracle_poses) {
        oracle.world_from_rig = world_from_start.inverse() * dataset->gt_world_from_rig(i);
        if (o.rig_params == "true" && dataset->has_gt_rig_params() &&
            dataset->gt_rig_model() == odo.rig_model().name())
          oracle.rig_params = dataset->gt_rig_params(i);
        else
          oracle.rig_params = odo.rig_model().rest_params();
        use = &oracle;
      }
      const auto r = odo.track(bundle, use);
      writer.add_frame(bundle.index, r);
      ++done;
      progress.update(done, odometry_status_name(r.status));
    }
    odo.finish();
  } catch (...) {
    std::signal(SIGINT, previous);
    writer.finish(false, done);
    throw;
  }
  std::signal(SIGINT, previous);
  progress.done();
  writer.finish(!g_interrupted, done);
  if (g_interrupted)
    std::cerr << "flexvo run: interrupted after " << done << " frame(s); the files in " << o.out
              << " are complete for those frames\n";
  else if (!o.quiet)
    std::cerr << "flexvo run: " << done << " frames, " << odo.keyframe_count() << " keyframes -> "
              << o.out << "\n";
}

}  // namespace

void register_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  auto* cmd = app.add_subcommand("run", "Run the odometry on a dataset (KITTI, EuRoC, synthetic)");
  cmd->add_option("dataset", o->dataset, "Dataset folder")->required();
  cmd->add_option("--out", o->out, "Output folder (created)")->required();
  cmd->add_option("--format", o->format, "Dataset layout: auto, kitti, euroc, synth, middlebury")
      ->capture_default_str();
  cmd->add_option("--config", o->config, "Options YAML (keys as printed at start-up)");
  cmd->add_option("--pairs", o->pairs, "Camera pairs: L2L, intra, all, each optionally +S, or a list like 0-0,0-1");
  cmd->add_option("--rig-model", o->rig_model, "rigid, stereo5, stereo3, free_rotation (default: stereo3 for stereo, rigid otherwise)");
  cmd->add_option("--frames", o->frames, "Frame range A:B (B exclusive)");
  cmd->add_option("--set", o->sets, "Override one option, key=value (repeatable), e.g. tracker.huber_k=2");
  cmd->add_flag("--oracle-depth", o->oracle_depth, "Synthetic data: keyframes take the true inverse depth (tracking only)");
  cmd->add_flag("--oracle-poses", o->oracle_poses, "Synthetic data: poses come from the truth (mapping only)");
  cmd->add_option("--rig-params", o->rig_params, "With --oracle-poses: true (GT rig parameters) or rest")
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o] { run(*o); });
}

}  // namespace flexvo::cli
