// `flexvo bench kernels`: GPU-timestamp and wall time per kernel at the benchmark sizes.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>

#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/image_ops.h"
#include "runtime/reduce.h"
#include "tools/bench_util.h"
#include "tools/commands.h"

namespace flexvo::cli {
namespace {

struct KernelBenchOptions {
  int repeats = 20;
  std::string json_path;
  std::vector<std::string> sizes;
};

nlohmann::json bench_kernels(const KernelBenchOptions& o) {
  vk::Context ctx(vk::ContextOptions::from_env());
  vk::ImageOps ops(ctx);
  vk::Reducer reducer(ctx);
  const std::vector<BenchSize> sizes = parse_bench_sizes(o.sizes, 1);
  nlohmann::json out;
  out["device"] = ctx.info().name;
  out["driver"] = ctx.info().driver;
  out["repeats"] = o.repeats;
  out["reduce_variant"] = reducer.variant() == vk::ReduceVariant::kSubgroup ? "subgroup" : "shared";
  std::printf("device: %s (%s)\n", ctx.info().name.c_str(), ctx.info().driver.c_str());
  std::printf("%-10s %-18s %12s %12s %12s\n", "size", "kernel", "gpu med ms", "gpu min ms",
              "wall med ms");
  std::mt19937 rng(1);
  for (const auto& size : sizes) {
    auto pyr = ops.make_pyramid(size.width, size.height, 5);
    std::vector<uint8_t> px(size_t(pyr.raw_stride) * size.height);
    for (auto& p : px) p = uint8_t(rng());
    ops.upload_u8(pyr, px.data(), pyr.raw_stride);
    const uint32_t n = uint32_t(size.width) * size.height;
    vk::Buffer reduce_in(ctx, size_t(n) * vk::kReduceWidth * sizeof(float));
    vk::Buffer reduce_out(ctx, vk::kReduceWidth * sizeof(float));
    const auto& l0 = pyr.sizes[0];
    const auto& l1 = pyr.sizes[1];
    struct Item {
      std::string name;
      std::function<void(vk::Stream&)> record;
    };
    std::vector<Item> items = {
        {"u8_to_float", [&](vk::Stream& s) {
           ops.record_convert(s, pyr.raw, {l0.width, l0.height, pyr.raw_stride, 0}, pyr.intensity);
         }},
        {"downsample", [&](vk::Stream& s) {
           ops.record_downsample(s, pyr.intensity, pyr.intensity,
                                 {l0.width, l0.height, l1.width, l1.height, 0, pyr.offsets[1]});
         }},
        {"gradients", [&](vk::Stream& s) {
           ops.record_gradients(s, pyr.intensity, pyr.gradient, {l0.width, l0.height, 0, 0});
         }},
        {"pyramid_5_levels", [&](vk::Stream& s) { ops.record_build(s, pyr); }},
        {"reduce29", [&](vk::Stream& s) { reducer.record(s, reduce_in, n, 0, reduce_out, 0); }},
    };
    vk::Stream stream(ctx);
    for (const auto& item : items) {
      std::vector<double> gpu, wall;
      for (int r = 0; r < o.repeats + 1; ++r) {
        const double t0 = now_ms();
        stream.begin_stage(item.name);
        item.record(stream);
        stream.end_stage();
        stream.submit_and_wait();
        const double t1 = now_ms();
        if (r == 0) continue;  // warm-up
        gpu.push_back(stream.stage_times()[0].gpu_ms);
        wall.push_back(t1 - t0);
      }
      const auto g = stats_of(gpu), w = stats_of(wall);
      std::printf("%-10s %-18s %12.3f %12.3f %12.3f\n", size.label().c_str(), item.name.c_str(),
                  g.median, g.min, w.median);
      out["results"].push_back({{"size", size.label()}, {"kernel", item.name},
                                {"gpu_median_ms", g.median}, {"gpu_min_ms", g.min},
                                {"wall_median_ms", w.median}, {"wall_min_ms", w.min}});
    }
  }
  return out;
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Benchmarks (medians of repeated runs, with the device name)");
  bench->require_subcommand(1);
  auto o = std::make_shared<KernelBenchOptions>();
  auto* k = bench->add_subcommand("kernels", "Time the image and reduction kernels at 640x480, 1241x376, 1280x720, 2048x2048");
  k->add_option("--repeats", o->repeats, "Timed repetitions per kernel (after one warm-up)")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  k->add_option("--json", o->json_path, "Also write the results as JSON to this file");
  k->add_option("--size", o->sizes, "Only these sizes (WxH, repeatable)");
  register_bench_pipeline(*bench);
  register_track_bench(*bench);
  k->callback([o] { write_bench_json(o->json_path, bench_kernels(*o)); });
}

}  // namespace flexvo::cli
