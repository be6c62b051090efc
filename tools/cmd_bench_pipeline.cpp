// `flexvo bench map` (mapper stages at the benchmark sizes) and `flexvo bench run` (ms per frame
// and per stage of the whole odometry on synthetic presets). Inputs are rendered into a
// temporary folder first (not timed).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "runtime/context.h"
#include "runtime/error.h"
#include "tools/bench_util.h"
#include "tools/commands.h"
#include "tools/run_outputs.h"
#include "vo/camera_pairs.h"
#include "vo/device_limits.h"
#include "vo/frame.h"
#include "vo/io/dataset.h"
#include "vo/mapper.h"
#include "vo/odometry.h"
#include "vo/synth/synth.h"

namespace flexvo::cli {
namespace fs = std::filesystem;
namespace {

struct PipelineBenchOptions {
  int repeats = 5;
  int frames = 20;
  std::string json_path;
  std::vector<std::string> sizes;
  std::string work_dir;
  std::string dataset;  // bench run --dataset: the user's own data instead of the presets
  std::string frames_spec;
  std::string pairs;
  std::vector<std::string> sets;  // bench run --set key=value
};

fs::path work_dir(const PipelineBenchOptions& o) {
  fs::path d = o.work_dir.empty() ? fs::temp_directory_path() / "flexvo_bench" : fs::path(o.work_dir);
  std::error_code ec;
  fs::create_directories(d, ec);
  if (ec) throw Error(d.string() + ": cannot create the benchmark work folder: " + ec.message());
  return d;
}

fs::path render(const fs::path& dir, const std::string& preset, int frames, const BenchSize* size) {
  synth::SynthOptions so;
  so.preset = preset;
  so.frames = frames;
  if (size) {
    so.width = size->width;
    so.height = size->height;
  }
  so.write_depth = false;
  const fs::path out = dir / (preset + (size ? "_" + size->label() : std::string()) + "_" +
                              std::to_string(frames));
  if (!fs::exists(out / "dataset.yaml")) {
    std::fprintf(stderr, "rendering %s (%d frames%s) for the benchmark...\n", preset.c_str(), frames,
                 size ? (" at " + size->label()).c_str() : "");
    synth::write_sequence(so, out);
  }
  return out;
}

void bench_map(const PipelineBenchOptions& o) {
  vk::Context ctx(vk::ContextOptions::from_env());
  const fs::path dir = work_dir(o);
  nlohmann::json out;
  out["device"] = ctx.info().name;
  out["repeats"] = o.repeats;
  std::printf("device: %s (%s)\n", ctx.info().name.c_str(), ctx.info().driver.c_str());
  std::printf("%-10s %-36s %12s %12s\n", "size", "stage", "gpu med ms", "gpu min ms");
  for (const auto& size : parse_bench_sizes(o.sizes, 16)) {
    auto ds = open_dataset(render(dir, "paper-720p", 3, &size));
    const Rig& rig = ds->rig();
    MapperOptions mo;
    mo.pairs = "all+S";
    // A size beyond the device's limits (on lavapipe the observations of 2048x2048 with all+S
    // exceed its storage-buffer range) is reported and the other sizes are still timed.
    try {
      check_rig_fits_device(ctx, rig, TrackerOptions{},
                            parse_pairs(mo.pairs, rig.num_cameras(), "pairs"), size.label());
    } catch (const Error& e) {
      std::printf("%-10s refused by the device: %s\n", size.label().c_str(), e.what());
      out["results"].push_back({{"size", size.label()}, {"refused", e.what()}});
      continue;
    }
    vk::ImageOps ops(ctx);
    GpuFrame f0(ctx, ops, rig, 5), f1(ctx, ops, rig, 5), f2(ctx, ops, rig, 5);
    vk::Stream s(ctx);
    f0.upload_and_record(s, ds->frame(0).images);
    f1.upload_and_record(s, ds->frame(1).images);
    f2.upload_and_record(s, ds->frame(2).images);
    s.submit_and_wait();
    Mapper mapper(ctx, rig, mo);
    std::vector<Eigen::Isometry3d> cfr;
    for (int c = 0; c < rig.num_cameras(); ++c) cfr.push_back(rig.cam_from_rig(c));
    const Eigen::Isometry3d f1_from_k = ds->gt_world_from_rig(1).inverse() * ds->gt_world_from_rig(0);
    const Eigen::Isometry3d f2_from_k = ds->gt_world_from_rig(2).inverse() * ds->gt_world_from_rig(0);
    std::map<std::string, std::vector<double>> times;
    for (int r = 0; r < o.repeats + 1; ++r) {
      std::vector<std::pair<std::string, std::vector<vk::StageTime>>> calls;
      mapper.initialise(f0, cfr);
      calls.push_back({"init", mapper.stage_times()});
      mapper.update(f1, f1_from_k, cfr);
      calls.push_back({"update", mapper.stage_times()});
      mapper.propagate_to(f2, f2_from_k, cfr);
      calls.push_back({"new_keyframe", mapper.stage_times()});
      if (r == 0) continue;  // warm-up
      for (const auto& [call, st] : calls)
        for (const auto& t : st) times[call + "/" + t.name].push_back(t.gpu_ms);
    }
    for (const auto& [name, v] : times) {
      const auto st = stats_of(v);
      std::printf("%-10s %-36s %12.2f %12.2f\n", size.label().c_str(), name.c_str(), st.median, st.min);
      out["results"].push_back({{"size", size.label()}, {"stage", name},
                                {"gpu_median_ms", st.median}, {"gpu_min_ms", st.min}});
    }
  }
  write_bench_json(o.json_path, out);
}

// Times one dataset with the default options (pairs and --set as given): median and p95 ms per
// stage and the median device-independent work counters per frame. The first frame
// (initialisation) is not a per-frame cost and is left out.
void bench_dataset(vk::Context& ctx, Dataset& ds, const std::vector<size_t>& frames,
                   const std::string& label, const std::string& pairs,
                   const std::vector<std::string>& sets, nlohmann::json& out) {
  OdometryOptions opt;
  if (!pairs.empty()) opt.pairs = pairs;
  opt.validate("--pairs");
  apply_set_options(opt, sets);
  opt.validate("--set");
  Odometry odo(ctx, ds.rig(), opt);
  std::map<std::string, std::vector<double>> times, counters;
  int keyframes = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    const auto r = odo.track(ds.frame(frames[k]));
    if (k == 0) continue;
    keyframes += r.is_keyframe;
    times["frame"].push_back(r.total_ms);
    for (const auto& [name, v] : r.times.ms) times[name].push_back(v);
    for (const auto& [name, v] : r.counters) counters[name].push_back(v);
  }
  const auto& cam = odo.pinhole_rig().cameras[0];  // the processing size (image_scale)
  const std::string size = std::to_string(cam.width) + "x" + std::to_string(cam.height);
  const std::string used = opt.pairs;
  for (const auto& [name, v] : times) {
    const auto st = stats_of(v);
    std::printf("%-16s %-7s %-10s %-26s %12.1f %12.1f\n", label.c_str(), used.c_str(), size.c_str(),
                name.c_str(), st.median, st.p95);
    out["results"].push_back({{"input", label}, {"pairs", used}, {"size", size}, {"stage", name},
                              {"median_ms", st.median}, {"p95_ms", st.p95}});
  }
  std::printf("%-16s %-7s %-10s %d keyframes in %zu frames; work per frame (median over frames, "
              "0 where a frame did none):\n", label.c_str(), used.c_str(), size.c_str(), keyframes + 1,
              frames.size());
  for (auto& [name, v] : counters) {
    v.resize(frames.size() - 1, 0.0);
    const auto st = stats_of(v);
    std::printf("    %-36s %14.4g   (p95 %.4g)\n", name.c_str(), st.median, st.p95);
    out["counters"][label][name] = {{"median", st.median}, {"p95", st.p95}};
  }
}

void bench_run(const PipelineBenchOptions& o) {
  vk::Context ctx(vk::ContextOptions::from_env());
  nlohmann::json out;
  out["device"] = ctx.info().name;
  std::printf("device: %s (%s)\n", ctx.info().name.c_str(), ctx.info().driver.c_str());
  std::printf("%-16s %-7s %-10s %-26s %12s %12s\n", "input", "pairs", "size", "stage", "median ms", "p95 ms");
  if (!o.dataset.empty()) {
    auto ds = open_dataset(o.dataset);
    const auto frames = parse_frames(o.frames_spec, ds->size());
    if (frames.size() < 2) throw Error("--frames: a benchmark needs at least 2 frames");
    out["dataset"] = o.dataset;
    bench_dataset(ctx, *ds, frames, fs::path(o.dataset).filename().string(), o.pairs, o.sets,
                  out);
    write_bench_json(o.json_path, out);
    return;
  }
  if (!o.frames_spec.empty())
    throw Error("--frames: only with --dataset (the presets use --preset-frames)");
  const fs::path dir = work_dir(o);
  struct Case {
    std::string preset, pairs;
  };
  const std::vector<Case> cases = {{"kitti-like", "L2L+S"}, {"paper-720p", "all+S"}, {"ladybug6", "intra"}};
  const auto sizes = o.sizes.empty() ? std::vector<BenchSize>{} : parse_bench_sizes(o.sizes, 16);
  out["frames"] = o.frames;
  for (const auto& c : cases) {
    auto ds = open_dataset(render(dir, c.preset, o.frames, sizes.empty() ? nullptr : &sizes[0]));
    std::vector<size_t> all(ds->size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    bench_dataset(ctx, *ds, all, c.preset, o.pairs.empty() ? c.pairs : o.pairs, o.sets, out);
  }
  write_bench_json(o.json_path, out);
}

}  // namespace

void register_bench_pipeline(CLI::App& bench) {
  auto o = std::make_shared<PipelineBenchOptions>();
  auto* m = bench.add_subcommand("map", "Mapper GPU stage times (search, fusion, regularisation, propagation, static stereo) at 640x480, 1241x376, 1280x720, 2048x2048");
  m->add_option("--repeats", o->repeats, "Timed repetitions (after one warm-up)")->check(CLI::Range(1, 1000))->capture_default_str();
  m->add_option("--size", o->sizes, "Only these sizes (WxH, repeatable)");
  m->add_option("--json", o->json_path, "Also write the results as JSON");
  m->add_option("--work-dir", o->work_dir, "Where the rendered inputs are kept (default: a temp folder)");
  m->callback([o] { bench_map(*o); });
  auto* r = bench.add_subcommand("run", "ms per frame and per stage, and the work counters, of the odometry: a --dataset, or the presets kitti-like L2L+S, paper-720p all+S, ladybug6 intra");
  r->add_option("--dataset", o->dataset, "Time this dataset (any layout flexvo run reads) instead of the presets");
  r->add_option("--frames", o->frames_spec, "With --dataset: frames A:B[:S] (as flexvo run)");
  r->add_option("--preset-frames", o->frames, "Frames per preset")->check(CLI::Range(3, 10000))->capture_default_str();
  r->add_option("--pairs", o->pairs, "Camera pairs (default: the dataset's default, or per preset)");
  r->add_option("--size", o->sizes, "Render every preset at this size (WxH) instead of its own");
  r->add_option("--set", o->sets, "Override one option, key=value (repeatable), as flexvo run");
  r->add_option("--json", o->json_path, "Also write the results as JSON");
  r->add_option("--work-dir", o->work_dir, "Where the rendered inputs are kept (default: a temp folder)");
  r->callback([o] { bench_run(*o); });
}

}  // namespace flexvo::cli
