// The first-frame calibration's patch matcher (shaders/stereo_match.comp) against its CPU
// reference (tests/reference/stereo_match_reference.cpp), on a rendered bent rig and on a real
// KITTI frame; and the rig parameters fitted to each set of matches.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <utility>

#include "reference/stereo_match_reference.h"
#include "runtime/image_ops.h"
#include "runtime/stream.h"
#include "support/synth_support.h"
#include "support/test_support.h"
#include "vo/io/dataset.h"

namespace flexvo {
namespace {

struct Compared {
  size_t reference = 0, kernel = 0, common = 0;
  double max_px = 0;  // largest distance between the two matches of one patch, in camera j px
  size_t apart = 0;   // patches whose two matches lie more than 0.02 px apart
  Eigen::VectorXd fit_reference, fit_kernel;
};

Compared compare(const Dataset& ds, const RigModel& model, const Eigen::VectorXd& theta0,
                 const std::vector<CameraPair>& pairs) {
  auto& ctx = test::context();
  vk::ImageOps ops(ctx);
  GpuFrame frame(ctx, ops, ds.rig(), 1);
  vk::Stream stream(ctx);
  frame.upload_and_record(stream, ds.frame(0).images);
  stream.submit_and_wait();
  const auto t0 = std::chrono::steady_clock::now();
  const auto ref = reference::match_static_pairs(frame, model, pairs, theta0);
  StaticPairMatcher matcher(ctx);
  std::vector<gpu::StereoMatchCell> cells;
  const auto t1 = std::chrono::steady_clock::now();
  const auto gpu = matcher.match(frame, model, pairs, theta0, &cells);
  const auto t2 = std::chrono::steady_clock::now();
  test::diagf("reference %.0f ms, kernel %.0f ms\n",
              std::chrono::duration<double, std::milli>(t1 - t0).count(),
              std::chrono::duration<double, std::milli>(t2 - t1).count());
  Compared c;
  c.reference = ref.size();
  c.kernel = gpu.size();
  std::map<std::tuple<int, long, long>, Eigen::Vector3d> by_patch;
  auto key = [](const StereoMatch& m) {
    return std::make_tuple(m.i, std::lround(m.xi.x() * 1e6), std::lround(m.xi.y() * 1e6));
  };
  for (const auto& m : ref) by_patch[key(m)] = m.xj;
  for (const auto& m : gpu) {
    const auto it = by_patch.find(key(m));
    if (it == by_patch.end()) continue;
    ++c.common;
    const double fx = frame.intrinsics(m.j)[0].fx;
    const double px = (m.xj - it->second).head<2>().norm() * fx;
    c.max_px = std::max(c.max_px, px);
    if (px > 0.02) ++c.apart;
  }
  std::vector<double> fx;
  for (int cam = 0; cam < frame.num_cameras(); ++cam) fx.push_back(frame.intrinsics(cam)[0].fx);
  c.fit_reference = fit_static_params(ref, model, fx, theta0);
  c.fit_kernel = fit_static_params(gpu, model, fx, theta0);
  test::diagf("matches: reference %zu, kernel %zu, common %zu, %zu more than 0.02 px apart, "
              "max distance %.4f px\n",
              c.reference, c.kernel, c.common, c.apart, c.max_px);
  return c;
}

void expect_parity(const Compared& c, const RigModel& model, size_t min_matches = 100) {
  ASSERT_GE(c.reference, min_matches);
  // Float against double: a patch whose ZNCC lies at a threshold (0.9, or a runner-up 0.02
  // below the best) may fall either side; no more than 1% of them.
  EXPECT_GE(double(c.common), 0.99 * double(c.reference));
  EXPECT_GE(double(c.common), 0.99 * double(c.kernel));
  // A patch on an edge along the line has a nearly flat ZNCC across it: float and double may
  // settle one integer position apart before the parabola. At most 1% of them, by under 1 px.
  EXPECT_LE(double(c.apart), 0.01 * double(c.common));
  EXPECT_LT(c.max_px, 1.0);
  const auto names = model.param_names();
  for (int p = 0; p < c.fit_reference.size(); ++p)
    EXPECT_NEAR(c.fit_kernel[p] * 180 / M_PI, c.fit_reference[p] * 180 / M_PI, 0.002) << names[p];
}

// paper-720p is bent at frame 0 (roll -0.42, tilt 0.53 deg): the matches lie off the rest
// epipolar lines by several pixels, which the band has to find.
TEST(StereoMatch, KernelMatchesReferenceOnABentRig) {
  auto ds = open_dataset(test::render_synth("static_match_paper", "paper-720p", 1, 640, 360));
  auto model = make_rig_model("stereo3", ds->rig(), {});
  const Compared c = compare(*ds, *model, model->rest_params(), {{0, 1}, {1, 0}});
  expect_parity(c, *model);
  // Both fits find the bend (pan is not fitted).
  const Eigen::VectorXd gt = ds->gt_rig_params(0);
  const auto names = model->param_names();
  for (int p = 0; p < gt.size(); ++p) {
    if (names[p] == "pan") continue;
    EXPECT_NEAR(c.fit_kernel[p] * 180 / M_PI, gt[p] * 180 / M_PI, 0.05) << names[p];
  }
}

// A small image: flex-3deg at 128x128, whose 16-px cells (64 per camera) gave 25 matches over
// the pair; the cells are halved there (stereo_match_cell), and the kernel and the reference
// take the same cells.
TEST(StereoMatch, KernelMatchesReferenceOnASmallImage) {
  auto ds = open_dataset(test::render_synth("static_match_flex128", "flex-3deg", 1, 128, 128, 2));
  EXPECT_EQ(stereo_match_cell(128, 128), 8);
  EXPECT_EQ(stereo_match_cell(256, 256), 16);
  auto model = make_rig_model("stereo3", ds->rig(), {});
  const Compared c = compare(*ds, *model, model->rest_params(), {{0, 1}, {1, 0}});
  // 57 matches (25 with 16-px cells): above the fit's 30.
  expect_parity(c, *model, 50);
}

TEST(StereoMatch, KernelMatchesReferenceOnRealKitti) {
  FLEXVO_REQUIRE_DATA(dir, "kitti06_f0-50");
  auto ds = open_dataset(dir);
  auto model = make_rig_model("stereo3", ds->rig(), {});
  // One direction (the CPU reference takes about 2 s per direction at 1226x370).
  const Compared c = compare(*ds, *model, model->rest_params(), {{0, 1}});
  expect_parity(c, *model);
}

}  // namespace
}  // namespace flexvo
