// `flexvo bench track`: time per LM iteration and per frame, and points per second, for a
// stereo rig at the benchmark sizes with L2L and all pairs (synthetic textured images).
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "rigs/rig_model.h"
#include "rigs/se3.h"
#include "runtime/context.h"
#include "runtime/error.h"
#include "tools/bench_util.h"
#include "tools/commands.h"
#include "vo/frame.h"
#include "vo/tracker.h"

namespace flexvo::cli {
namespace {

struct TrackBenchOptions {
  int frames = 5;
  std::string json_path;
  std::vector<std::string> sizes;
  std::vector<std::string> pairs = {"L2L", "all"};
  std::string rig_model = "stereo3";
};

cv::Mat textured(int w, int h, uint64_t seed) {
  cv::Mat f(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 2.0);
  cv::normalize(f, f, 0, 255, cv::NORM_MINMAX);
  cv::Mat u8;
  f.convertTo(u8, CV_8U);
  return u8;
}

Rig bench_rig(int w, int h) {
  Rig rig;
  rig.rig_frame = "rig";
  for (int i = 0; i < 2; ++i) {
    CameraCalibration c;
    c.name = "cam" + std::to_string(i);
    c.width = w;
    c.height = h;
    c.fx = c.fy = 0.7 * w;
    c.cx = 0.5 * (w - 1);
    c.cy = 0.5 * (h - 1);
    c.rig_from_cam.translation() = Eigen::Vector3d(0.4 * i, 0, 0);
    rig.cameras.push_back(c);
  }
  return rig;
}

nlohmann::json bench_track(const TrackBenchOptions& o) {
  vk::Context ctx(vk::ContextOptions::from_env());
  vk::ImageOps ops(ctx);
  vk::Stream stream(ctx);
  const std::vector<BenchSize> sizes = parse_bench_sizes(o.sizes, 32);
  nlohmann::json out;
  out["device"] = ctx.info().name;
  out["driver"] = ctx.info().driver;
  out["frames"] = o.frames;
  out["rig_model"] = o.rig_model;
  std::printf("device: %s (%s), rig model %s, brightness on\n", ctx.info().name.c_str(),
              ctx.info().driver.c_str(), o.rig_model.c_str());
  std::printf("%-10s %-6s %10s %8s %12s %12s %12s %12s\n", "size", "pairs", "kf points",
              "iters", "gpu ms/iter", "wall ms/iter", "wall ms/frm", "Mpoints/s");
  for (const auto& size : sizes) {
    const Rig rig = bench_rig(size.width, size.height);
    GpuFrame kf(ctx, ops, rig, 5), fr(ctx, ops, rig, 5);
    std::vector<cv::Mat> images, depth;
    for (int c = 0; c < 2; ++c) {
      images.push_back(textured(size.width, size.height, 10 + c));
      cv::Mat d(size.height, size.width, CV_32F);
      for (int y = 0; y < size.height; ++y)
        for (int x = 0; x < size.width; ++x)
          d.at<float>(y, x) = float(0.1 + 0.3 * x / size.width + 0.2 * y / size.height);
      depth.push_back(d);
    }
    kf.upload_and_record(stream, images);
    fr.upload_and_record(stream, images);
    stream.submit_and_wait();
    for (const auto& pairs : o.pairs) {
      auto model = make_rig_model(o.rig_model, rig);
      TrackerOptions topt;
      topt.tracking_pairs = pairs;
      Tracker tracker(ctx, rig, *model, topt);
      tracker.set_keyframe(kf, depth, model->rest_params());
      uint32_t kf_points = 0;
      for (int c = 0; c < 2; ++c) kf_points += tracker.keyframe_points().count(c, 0);
      std::vector<double> gpu_iter, wall_iter, wall_frame, mpps;
      int iters = 0;
      for (int f = 0; f < o.frames + 1; ++f) {
        Vec6 xi;
        xi << 0.01, -0.005, 0.02, 0.002, -0.003, 0.001;  // start off, so LM has work
        const TrackResult r = tracker.track(fr, se3_exp(xi), model->rest_params());
        if (f == 0) continue;  // warm-up
        iters = r.iterations;
        gpu_iter.push_back(r.gpu_ms / r.submissions);
        wall_iter.push_back(r.wall_ms / r.submissions);
        wall_frame.push_back(r.wall_ms);
        const double t = r.gpu_ms > 0 ? r.gpu_ms : r.wall_ms;
        mpps.push_back(r.points_evaluated / (t * 1e-3) * 1e-6);
      }
      const auto g = stats_of(gpu_iter), wi = stats_of(wall_iter), wf = stats_of(wall_frame),
                 m = stats_of(mpps);
      std::printf("%-10s %-6s %10u %8d %12.3f %12.3f %12.2f %12.1f\n", size.label().c_str(),
                  pairs.c_str(), kf_points, iters, g.median, wi.median, wf.median, m.median);
      out["results"].push_back({{"size", size.label()}, {"pairs", pairs},
                                {"keyframe_points_level0", kf_points}, {"iterations", iters},
                                {"gpu_ms_per_iteration", g.median},
                                {"wall_ms_per_iteration", wi.median},
                                {"wall_ms_per_frame", wf.median}, {"mpoints_per_s", m.median}});
    }
  }
  return out;
}

}  // namespace

// Adds `track` under the `bench` subcommand.
void register_track_bench(CLI::App& bench) {
  auto o = std::make_shared<TrackBenchOptions>();
  auto* t = bench.add_subcommand(
      "track", "Time tracking (per LM iteration, per frame, points/s) for stereo at "
               "640x480, 1241x376, 1280x720, 2048x2048 with L2L and all pairs");
  t->add_option("--frames", o->frames, "Timed frames per case (after one warm-up)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  t->add_option("--size", o->sizes, "Only these sizes (WxH, repeatable)");
  t->add_option("--pairs", o->pairs, "Pair presets to time (repeatable)")->capture_default_str();
  t->add_option("--rig-model", o->rig_model, "Rig model (rigid, stereo5, stereo3)")
      ->capture_default_str();
  t->add_option("--json", o->json_path, "Also write the results as JSON to this file");
  t->callback([o] { write_bench_json(o->json_path, bench_track(*o)); });
}

}  // namespace flexvo::cli
