// The full odometry (vo::Odometry) end to end: accuracy against ground truth on a rendered
// rigid stereo sequence and on real EuRoC data (the drone stands still), and the API's
// handling of bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <string>

#include "rigs/se3.h"
#include "runtime/error.h"
#include "support/synth_support.h"
#include "support/test_support.h"
#include "vo/device_limits.h"
#include "vo/eval/depth_eval.h"
#include "vo/eval/eval.h"
#include "vo/io/dataset.h"
#include "vo/odometry.h"
#include "vo/synth/synth.h"

namespace flexvo {
namespace {

std::filesystem::path render_kitti_like(int frames) {
  return test::render_synth("odometry_kitti_like", "kitti-like", frames, 620, 188);
}

struct RunResult {
  std::vector<OdometryResult> results;
  AssociatedPoses poses;  // est: each frame's pose with the later revisions applied (as flexvo run writes)
  std::vector<Eigen::Isometry3d> reported;  // each frame's pose as its own result gave it
  // Each frame's rig parameters with the later revisions applied (as flexvo run writes them).
  std::vector<Eigen::VectorXd> params;
};

// Stereo options with the pairs L2L+S; rig model as given ("auto": stereo3 for two cameras).
OdometryOptions l2l_s(const std::string& rig_model = "auto") {
  OdometryOptions o;
  o.rig_model = rig_model;
  o.pairs = "L2L+S";
  return o;
}

RunResult run_all(const Dataset& ds, const OdometryOptions& options, size_t max_frames = SIZE_MAX) {
  Odometry odo(test::context(), ds.rig(), options);
  RunResult out;
  const size_t n = std::min(ds.size(), max_frames);
  for (size_t i = 0; i < n; ++i) {
    out.results.push_back(odo.track(ds.frame(i)));
    const OdometryResult& r = out.results.back();
    for (const auto& rv : r.revised)
      for (size_t j = 0; j < i; ++j)
        if (out.poses.timestamps_ns[j] == rv.timestamp_ns) {
          out.poses.est[j] = rv.world_from_rig;
          out.params[j] = rv.rig_params;
        }
    out.params.push_back(r.rig_params);
    out.poses.gt.push_back(ds.gt_world_from_rig(0).inverse() * ds.gt_world_from_rig(i));
    out.poses.est.push_back(r.world_from_rig);
    out.reported.push_back(r.world_from_rig);
    out.poses.timestamps_ns.push_back(ds.timestamp_ns(i));
  }
  out.poses.gt_count = out.poses.est_count = n;
  return out;
}

// Issue 7 target: kitti-like rigid stereo with L2L+S, ATE <= 0.5% of the path.
TEST(Odometry, KittiLikeRigidStereoL2LS) {
  auto ds = open_dataset(render_kitti_like(24));
  const OdometryOptions o = l2l_s("rigid");
  const auto run = run_all(*ds, o);
  const auto ev = evaluate_trajectory(run.poses);
  const double ate_percent = 100 * ev.ate_m.rmse / ev.path_length_m;
  test::diag() << "kitti-like 620x188, 24 frames: path " << ev.path_length_m << " m, ATE "
               << ev.ate_m.rmse << " m (" << ate_percent << "% of path), drift " << ev.drift_percent
               << "%\n";
  EXPECT_GT(ev.path_length_m, 5.0);
  EXPECT_LE(ate_percent, 0.5);
  // With L2L only camera 0 of a frame is read until it becomes a keyframe: camera 1 is
  // uploaded for keyframes only.
  const double camera_bytes = double(ds->rig().cameras[0].width) * ds->rig().cameras[0].height;
  int keyframes = 0;
  for (const auto& r : run.results) {
    EXPECT_TRUE(r.world_from_rig.matrix().allFinite());
    EXPECT_NE(r.status, OdometryStatus::kLost);
    EXPECT_EQ(r.counters.at("bytes_uploaded"), (r.is_keyframe ? 2 : 1) * camera_bytes);
    keyframes += r.is_keyframe;
  }
  EXPECT_GT(keyframes, 1);
  EXPECT_LT(keyframes, int(run.results.size()));
  EXPECT_EQ(run.results[0].status, OdometryStatus::kInitialising);
  EXPECT_TRUE(run.results[0].is_keyframe);
}

// The keyframes of a rigid L2L+S run in which every keyframe rule is out of reach but those
// `set` brings back; no frame may be lost.
std::vector<size_t> keyframes_by(const Dataset& ds, const std::function<void(KeyframeOptions&)>& set) {
  OdometryOptions o = l2l_s("rigid");
  o.keyframe.distance = 1e6;
  o.keyframe.first_distance = 1e6;
  o.keyframe.rms_ratio = 0;
  o.keyframe.angle_deg = 1e6;
  o.keyframe.min_valid_share = 0;
  o.keyframe.max_frames = 1000;
  set(o.keyframe);
  std::vector<size_t> out;
  const auto run = run_all(ds, o);
  for (size_t i = 0; i < run.results.size(); ++i) {
    EXPECT_NE(run.results[i].status, OdometryStatus::kLost) << "frame " << i;
    if (run.results[i].is_keyframe) out.push_back(i);
  }
  return out;
}

// keyframe.min_frames: a keyframe other than a map's first is not replaced by distance within
// its first min_frames frames unless it is beyond keyframe.far_distance or has turned by more
// than keyframe.far_angle_deg (issue 12: at driving
// speed a keyframe no more often than every third frame). Every other rule out of reach and
// every frame past `distance`, so the keyframes are where the frame count alone puts them.
TEST(Odometry, KeyframeRuleMinFramesUnlessFar) {
  auto ds = open_dataset(render_kitti_like(12));
  auto keyframes = [&](int min_frames, double far_distance, double far_angle_deg = 1e6) {
    return keyframes_by(*ds, [&](KeyframeOptions& k) {
      k.distance = k.first_distance = 1e-6;
      k.min_frames = min_frames;
      k.far_distance = far_distance;
      k.far_angle_deg = far_angle_deg;
    });
  };
  // The map's first keyframe goes at once (first_distance), then every third frame.
  EXPECT_EQ(keyframes(3, 1e6), (std::vector<size_t>{0, 1, 4, 7, 10}));
  EXPECT_EQ(keyframes(4, 1e6), (std::vector<size_t>{0, 1, 5, 9}));
  // Beyond far_distance (here every frame's distance), or turned by more than far_angle_deg
  // (here any rotation), a young keyframe goes as well.
  const std::vector<size_t> every{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  EXPECT_EQ(keyframes(3, 1e-6), every);
  EXPECT_EQ(keyframes(3, 1e6, 1e-9), every);
}

// The keyframe rules one at a time, every other rule out of reach: keyframe.first_distance
// replaces the first keyframe of a map and no later one; keyframe.rms_ratio makes keyframes
// as the residual grows with the distance from the keyframe.
TEST(Odometry, KeyframeRulesFirstDistanceAndResidualRatio) {
  auto ds = open_dataset(render_kitti_like(12));
  auto keyframes = [&](double first_distance, double rms_ratio) {
    return keyframes_by(*ds, [&](KeyframeOptions& k) {
      k.first_distance = first_distance;
      k.rms_ratio = rms_ratio;
    });
  };
  EXPECT_EQ(keyframes(1e6, 0), std::vector<size_t>{0});
  // kitti-like moves about 0.26 m per frame with a mean inverse depth near 0.1-0.2 per m: the
  // first keyframe goes within a few frames at 0.12, and its successor stays.
  const auto first = keyframes(0.12, 0);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_LE(first[1], 6u);
  const auto by_rms = keyframes(1e6, 1.05);
  test::diag() << "keyframes by rms_ratio 1.05: " << by_rms.size() << " in 12 frames\n";
  EXPECT_GE(by_rms.size(), 2u);
}

// image_scale (a speed option): the pipeline runs on the cameras resampled to half size, with
// the pyramid's pixel-centre convention, and still follows the ground truth. Images of the
// wrong size are refused against the size given, not resampled; a scale that leaves fewer
// than 16 px a side is refused when the Odometry is made.
TEST(Odometry, ImageScaleRunsAtHalfSize) {
  auto ds = open_dataset(render_kitti_like(16));
  OdometryOptions o = l2l_s("rigid");
  o.image_scale = 0.5;
  {
    Odometry odo(test::context(), ds->rig(), o);
    const auto& given = ds->rig().cameras[1];
    const auto& used = odo.pinhole_rig().cameras[1];
    EXPECT_EQ(used.width, 310);
    EXPECT_EQ(used.height, 94);
    EXPECT_DOUBLE_EQ(used.fx, given.fx * 0.5);
    EXPECT_DOUBLE_EQ(used.cy, (given.cy + 0.5) * 0.5 - 0.5);
    auto bundle = ds->frame(0);
    bundle.images[1] = cv::Mat(94, 310, CV_8UC1, cv::Scalar(0));
    FLEXVO_EXPECT_ERROR(
        odo.track(bundle),
        "camera 1: image is 310x94 (type 0), expected 8-bit grey 620x188 as in the calibration");
  }
  const auto run = run_all(*ds, o);
  const auto ev = evaluate_trajectory(run.poses);
  const double ate_percent = 100 * ev.ate_m.rmse / ev.path_length_m;
  test::diag() << "kitti-like 620x188 at image_scale 0.5, 16 frames: path " << ev.path_length_m
               << " m, ATE " << ev.ate_m.rmse << " m (" << ate_percent << "% of path)\n";
  EXPECT_GT(ev.path_length_m, 3.0);
  EXPECT_LE(ate_percent, 0.3);
  for (const auto& r : run.results) EXPECT_NE(r.status, OdometryStatus::kLost);
  o.image_scale = 0.05;
  FLEXVO_EXPECT_ERROR(Odometry odo(test::context(), ds->rig(), o),
                      "image_scale 0.05: camera cam0 would be 31x9 pixels (from 620x188); "
                      "expected at least 16 pixels a side");
  o.image_scale = 1.5;
  FLEXVO_EXPECT_ERROR(Odometry odo(test::context(), ds->rig(), o),
                      "options: image_scale: expected a number in (0, 1], found 1.5");
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

std::filesystem::path render_paper720p(uint32_t seed, int frames, int w, int h) {
  return test::render_synth("odometry_paper720p_seed" + std::to_string(seed), "paper-720p", frames,
                            w, h, seed);
}

// A rig whose images exceed the device's limits is refused when the Odometry is made, before
// any allocation, naming the camera and the limit (not a raw vkCreateBuffer failure later).
TEST(Odometry, RefusesImagesBeyondTheDeviceLimits) {
  auto ds = open_dataset(render_kitti_like(2));
  Rig big = ds->rig();
  for (auto& cam : big.cameras) {
    cam.width = cam.height = 30000;
    cam.cx = cam.cy = 14999.5;
  }
  const std::string message =
      test::error_of([&] { Odometry odo(test::context(), big, OdometryOptions{}); });
  EXPECT_EQ(message.rfind("rig: cameras", 0), 0u) << message;
  EXPECT_NE(message.find("beyond the device's max"), std::string::npos) << message;
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// The depth observations are sized by the mapping pairs, as the mapper allocates them (one
// record per keyframe-camera pixel of each pair of the larger set), not by every camera paired
// with every camera: two 2560x1000 cameras need 163.84 MB with all+S (4 dynamic pairs) but
// 81.92 MB with L2L+S (2 static pairs; 16-byte records), which fits lavapipe's 128 MiB
// storage-buffer range (the full-size ladybug6 with intra+S likewise: 94.4 MB against 113.3 MB
// every camera with every camera). The depth states, one per pixel of every camera, are checked
// on their own.
TEST(Odometry, DepthObservationsAreSizedByTheMappingPairs) {
  auto ds = open_dataset(render_kitti_like(2));
  Rig wide = ds->rig();
  for (auto& cam : wide.cameras) {
    cam.width = 2560;
    cam.height = 1000;
    cam.cx = 1279.5;
    cam.cy = 499.5;
  }
  const uint64_t limit = test::context().info().max_storage_buffer_range;
  OdometryOptions o = l2l_s();
  EXPECT_EQ(depth_observation_records(wide, odometry_mapping_pairs(o, 2)), 2u * 2560000u);
  ASSERT_GE(limit, 81920000u);  // every Vulkan device: at least 128 MiB
  EXPECT_NO_THROW(check_rig_fits_device(test::context(), wide, o.tracker,
                                        odometry_mapping_pairs(o, 2), "rig"));
  { Odometry odo(test::context(), wide, o); }  // the mapper allocates what the check counted
  // The check's message with `pairs`: `refusal` and the device's range where that is below
  // `bytes`, none where it is not.
  auto expect = [&](const std::string& pairs, uint64_t bytes, const std::string& refusal) {
    o.pairs = pairs;
    const std::string message = test::error_of([&] {
      check_rig_fits_device(test::context(), wide, o.tracker, odometry_mapping_pairs(o, 2), "rig");
    });
    EXPECT_EQ(message, limit < bytes ? refusal + std::to_string(limit) + " bytes" : "(no error)");
  };
  expect("all+S", 163840000u,
         "rig: cameras: 5120000 pixels in 2 camera(s) with the mapping pairs all+S need a storage "
         "buffer of 163840000 bytes for the depth observations (10240000 records), beyond the "
         "device's maxStorageBufferRange of ");
  // Few pairs no longer bound the per-pixel state of every camera: 2560x2000 with L2L needs
  // 81.92 MB of observations (camera 0's pixels) but 163.84 MB of depth states (both cameras').
  for (auto& cam : wide.cameras) {
    cam.height = 2000;
    cam.cy = 999.5;
  }
  expect("L2L", 163840000u,
         "rig: cameras: 10240000 pixels in 2 camera(s) need a storage buffer of 163840000 bytes "
         "for the depth states, beyond the device's maxStorageBufferRange of ");
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// paper-720p `seed` (320x180, 40 frames unless given), all+S with the defaults: the ATE in % of
// path, the largest error of pan and of any rig parameter from frame `from` on (deg; each frame's
// parameters as flexvo run writes them, the frames before a pan settling revised by it), the true
// rig parameters at frame 0 (deg) and the results.
struct BentStartRun {
  double ate_pct = 0, max_pan_err_deg = 0, max_param_err_deg = 0, true_pan0_deg = 0;
  Eigen::VectorXd true_params0_deg;
  std::vector<OdometryResult> results;
};
BentStartRun run_bent_start(uint32_t seed, int frames = 40, int w = 320, int h = 180,
                            size_t from = 10) {
  auto ds = open_dataset(render_paper720p(seed, frames, w, h));
  OdometryOptions o;
  o.pairs = "all+S";
  auto run = run_all(*ds, o);
  const auto ev = evaluate_trajectory(run.poses);
  BentStartRun b;
  b.true_params0_deg = ds->gt_rig_params(0) * 180 / M_PI;
  b.true_pan0_deg = b.true_params0_deg[1];
  for (size_t i = from; i < ds->size(); ++i) {
    const Eigen::VectorXd err =
        (run.params[i] - ds->gt_rig_params(i)).cwiseAbs() * 180 / M_PI;
    b.max_pan_err_deg = std::max(b.max_pan_err_deg, err[1]);
    b.max_param_err_deg = std::max(b.max_param_err_deg, err.maxCoeff());
  }
  b.ate_pct = 100 * ev.ate_m.rmse / ev.path_length_m;
  b.results = std::move(run.results);
  test::diagf("[ odometry ] paper-720p seed %u %dx%d %d frames: ATE %.3f%% of path, max pan "
              "error %.4f deg, max rig parameter error %.4f deg (from frame %zu)\n",
              seed, w, h, frames, b.ate_pct, b.max_pan_err_deg, b.max_param_err_deg, from);
  return b;
}

// Issue 12: a rig already bent at the first frame, pan included. Seed 2's true pan at frame 0
// is -0.34 deg, which static stereo cannot see; the first keyframe's pan is settled when it
// is first replaced. With the defaults the pan error stays small and the trajectory follows
// the truth. Keeping the calibration's pan (initial_pan_range_deg 0) gave ATE 3.48% of path
// and a pan error of 0.364 deg on this sequence; the bounds below are under half of those.
TEST(Odometry, FlexedAtTheFirstFramePanIncluded) {
  const BentStartRun b = run_bent_start(2);
  ASSERT_LT(b.true_pan0_deg, -0.3);  // the case: pan well away from rest at frame 0
  // At this size (a quarter of the demo's pixels) the settled pan is ~0.1 deg off (measured
  // 1.006% and 0.104 deg, 0.81% and 0.085 deg since the settling refits roll and tilt, 0.91%
  // with the frames before the settling revised against that pan); at 640x360 100 frames it is
  // 0.01 deg off (docs/decisions.md, "Initial pan"; there the revisions give 0.057% -> 0.010%).
  EXPECT_LE(b.max_pan_err_deg, 0.15);
  EXPECT_LE(b.ate_pct, 1.5);
  for (const auto& r : b.results) EXPECT_NE(r.status, OdometryStatus::kReinitialised);
}

// Issue 12: the same with a pan error that biases the first-frame calibration's roll. Seed 7's
// true pan at frame 0 is -0.49 deg; the calibration, which holds pan at rest, puts roll 0.04
// deg off at this size (0.05 at 640x360). The pan settling refits roll and tilt at each
// candidate pan (docs/decisions.md, "Initial pan"). Measured at 320x180, 40 frames: max pan
// error after frame 10 0.036 -> 0.008 deg, ATE 1.10% -> 0.63% of path (recall@3% 0.60 -> 0.70)
// with the refit (0.006 deg, 0.64% since the settling frame updates the settled keyframe,
// 0.040% with the frames before the settling revised); the bounds lie between.
TEST(Odometry, PanSettlingRefitsTheCalibrationsRollAndTilt) {
  const BentStartRun b = run_bent_start(7);
  ASSERT_LT(b.true_pan0_deg, -0.45);  // the case
  EXPECT_LE(b.max_pan_err_deg, 0.02);
  EXPECT_LE(b.ate_pct, 0.85);
  for (const auto& r : b.results) EXPECT_NE(r.status, OdometryStatus::kReinitialised);
}

// The pan settling for a model that names no pan: free_rotation on a rig flexing as it does
// (paper-720p with `--flex-model free_rotation`: camera 1 alone turns), its pan direction a
// combination of camera 1's rotations (RigModel::pan_direction). Seed 41's camera 1 is turned
// by -0.15 deg about y at frame 0. Before free_rotation had a pan direction, its first-frame
// calibration fitted that toe-in freely and no settling ran: measured at 320x180, 40 frames,
// ATE 3.33% of path, cam1_ry up to 0.173 deg off from frame 10 on, recall@3% 0.06; with it
// 0.23%, 0.015 deg, 0.69 (640x360, 100 frames: 0.685% -> 0.017% of path).
TEST(Odometry, FreeRotationSettlesCamera1sToeIn) {
  synth::SynthOptions so = test::synth_options("paper-720p", 40, 320, 180, 41);
  so.flex_model = "free_rotation";
  so.write_depth = false;
  auto ds = open_dataset(test::render_synth("odometry_paper720p_free_seed41", so));
  ASSERT_EQ(ds->gt_rig_model(), "free_rotation");
  OdometryOptions o;
  o.rig_model = "free_rotation";
  o.pairs = "all+S";
  const auto run = run_all(*ds, o);
  double max_err_deg = 0;
  for (size_t i = 10; i < ds->size(); ++i)
    max_err_deg = std::max(
        max_err_deg, (run.params[i] - ds->gt_rig_params(i)).cwiseAbs().maxCoeff() * 180 / M_PI);
  const auto ev = evaluate_trajectory(run.poses);
  const double ate_pct = 100 * ev.ate_m.rmse / ev.path_length_m;
  test::diagf(
      "[ odometry ] paper-720p free_rotation seed 41 320x180 40 frames: ATE %.3f%% of "
      "path, max rig parameter error %.4f deg (from frame 10)\n",
      ate_pct, max_err_deg);
  EXPECT_LE(max_err_deg, 0.05);
  EXPECT_LE(ate_pct, 0.8);
  for (const auto& r : run.results) EXPECT_NE(r.status, OdometryStatus::kReinitialised);
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// flex-3deg `seed` at `size` x `size` (256 unless named), `frames` frames, all+S with the defaults: the first settling's
// pan, the true pan at frame 0, the largest pan error from frame 1 on (each frame's parameters
// as flexvo run writes them, the frames before the settling revised; deg) and the ATE in % of
// path. Every frame but the first is expected ok.
struct BentFlexRun {
  double settled_deg = NAN, true_pan0_deg = 0, max_pan_err_deg = 0, ate_pct = 0;
};
BentFlexRun run_bent_flex(uint32_t seed, int frames, int size = 256) {
  const std::string name = "odometry_flex3deg_seed" + std::to_string(seed) +
                           (size == 256 ? "" : "_" + std::to_string(size));
  auto ds = open_dataset(test::render_synth(name, "flex-3deg", frames, size, size, seed));
  OdometryOptions o;
  o.pairs = "all+S";
  const auto run = run_all(*ds, o);
  BentFlexRun b;
  b.true_pan0_deg = ds->gt_rig_params(0)[1] * 180 / M_PI;
  std::vector<Eigen::VectorXd> params;
  for (size_t i = 0; i < run.results.size(); ++i) {
    const OdometryResult& r = run.results[i];
    EXPECT_EQ(r.status, i == 0 ? OdometryStatus::kInitialising : OdometryStatus::kOk) << i;
    if (r.counters.count("initial_pan_deg") && std::isnan(b.settled_deg))
      b.settled_deg = r.counters.at("initial_pan_deg");
    params.push_back(r.rig_params);
    for (const auto& rv : r.revised)
      for (size_t j = 0; j + 1 < params.size(); ++j)
        if (ds->timestamp_ns(j) == rv.timestamp_ns) params[j] = rv.rig_params;
  }
  for (size_t i = 1; i < params.size(); ++i)
    b.max_pan_err_deg = std::max(
        b.max_pan_err_deg, std::abs(params[i][1] - ds->gt_rig_params(i)[1]) * 180 / M_PI);
  const auto ev = evaluate_trajectory(run.poses);
  b.ate_pct = 100 * ev.ate_m.rmse / ev.path_length_m;
  test::diagf("[ odometry ] flex-3deg seed %u %dx%d %d frames: settled pan %.3f deg (true "
              "%.3f), max pan error %.3f deg, ATE %.3f%% of path\n",
              seed, size, size, frames, b.settled_deg, b.true_pan0_deg, b.max_pan_err_deg,
              b.ate_pct);
  EXPECT_EQ(test::context().validation_message_count(), 0u);
  return b;
}

// Expects a bent flex run settled within pan_tol deg of its true pan at frame 0, its pan within
// 0.3 deg of the truth from frame 1 on, and its ATE within ate_pct % of path.
void expect_settled(const BentFlexRun& b, double pan_tol, double ate_pct) {
  EXPECT_NEAR(b.settled_deg, b.true_pan0_deg, pan_tol);
  EXPECT_LE(b.max_pan_err_deg, 0.3);
  EXPECT_LE(b.ate_pct, ate_pct);
}

// Issue 12: a rig bent beyond initial_pan_range_deg (1) at the first frame. Held-out flex-3deg
// seed 2 (256x256) is bent by -2.08 deg of pan, 3.0 of roll and 0.95 of tilt at frame 0. Its
// coarse candidates' error fell all the way to -2.0 deg, but every candidate from -1.0 on scored
// as lost for lying more than 0.1 mean depths from the constant-velocity prediction (tracked
// against the old pan's depth), and the grid ended at 1 deg: settled at -1.0, ATE 7.9% of path
// over these 16 frames (3.6% over the 301-frame loop, recall@3% 0.02). A candidate is now far
// only beyond a rescale of the prediction, the coarse grid walks on while its minimum is at an
// end, and the frames tracked before the settling accept a rescaled re-tracking: measured
// settled at -2.035 deg, ATE 0.52%, the largest pan error from frame 1 on 0.126 deg
// (docs/decisions.md, "Initial pan").
TEST(Odometry, PanSettlingWalksBeyondItsRange) {
  const BentFlexRun b = run_bent_flex(2, 16);
  ASSERT_LT(b.true_pan0_deg, -2.0);  // the case: beyond the range
  expect_settled(b, 0.2, 2.0);
}

// Issue 12: held-out flex-3deg seed 5, bent by -2.90 deg of pan, -2.42 of roll and 2.36 of tilt
// at frame 0. Its coarse candidates (depth re-triangulated from matches at rest pan) have a
// shallow minimum at -1.25 deg, so the coarse walk stops there, and the fine walk, still
// descending, stopped at the walked range (-1.5 deg; the 301-frame loop then ends at ATE 2.5%
// of path, recall@3% 0.03). Stopped there, the walk goes on with static stereo searched on the
// coarse step while the error falls: measured settled at -2.821 deg over these 12 frames.
TEST(Odometry, PanSettlingSearchesOnWhereTheCoarseGridStopped) {
  const BentFlexRun b = run_bent_flex(5, 12);
  ASSERT_LT(b.true_pan0_deg, -2.5);  // the case
  expect_settled(b, 0.2, 2.0);
}

// Issue 12: held-out flex-3deg seed 2 at the preset's own 512x512 (bent by -2.08 deg of pan, 3.0
// of roll and 0.95 of tilt at frame 0). There the coarse candidates' error is flat within its
// noise over +-1 deg (8.06-8.35), lowest at +0.5 deg, the wrong side, so nothing was walked and
// the pan settled at +0.48 deg (ATE 18.2% of path over these 12 frames, 17.3% over 40). The wide
// scan beyond the grid (+-1.5 to 3.0 deg) finds its lowest error at -2.0 deg (6.64), confirmed
// by static stereo searched there: measured settled at -1.941 deg, ATE 1.41% of path; with the
// first-frame calibration matched again about its fit, -1.929 deg, 1.20% (docs/decisions.md,
// "Rigs bent beyond the range").
TEST(Odometry, PanSettlingScansWideWhereTheGridIsFlat) {
  const BentFlexRun b = run_bent_flex(2, 12, 512);
  ASSERT_LT(b.true_pan0_deg, -2.0);  // the case
  expect_settled(b, 0.25, 3.0);
}

// Issue 12: held-out flex-3deg seed 2 at 128x128 (the soak's size). Its first-frame calibration
// had 25 matches over the stereo pair, below the fit's 30 (16-px cells: 64 per camera), so the
// first keyframe kept the rest roll and tilt (the truth 3.0 and 0.95 deg), and the pan settled
// at -0.47 deg of -2.08 (ATE 15.7% of path over these 16 frames). With the cells halved on small
// images (stereo_match_cell): measured settled at -2.122 deg, ATE 0.29%.
TEST(Odometry, PanSettlingOnASmallImage) {
  const BentFlexRun b = run_bent_flex(2, 16, 128);
  ASSERT_LT(b.true_pan0_deg, -2.0);  // the case
  expect_settled(b, 0.2, 2.0);
}

// Issue 12: a rig bent in every parameter at the first frame, whose settling frame is tracked
// into a basin of the first keyframe's depth at the wrong pan. paper-720p seed 11 (true roll,
// pan, tilt 0.52, 0.57, 0.53 deg at frame 0; at 640x360, where it happens) tracked its settling
// frame (frame 2) 3 m from a predicted step of 0.34 m, and the candidates started from there
// settled pan at +0.96 deg. A start that far from the constant-velocity prediction is replaced by
// the prediction (docs/decisions.md, "Initial pan"). Measured over 12 frames: before, ATE 8.58%
// of path and the largest rig parameter error from frame 2 on 0.366 deg; after, 1.27% and
// 0.032 deg (over 100 frames: 18.2% with a runaway at frame 3, after 0.60%); 0.59% with frame 1
// revised at the settling (TheSettlingRevisesTheFramesTrackedBeforeIt). Since frame 2 is retried
// where it explains the frame worse than its start (docs/decisions.md, "Standing still") the
// settling comes at frame 4 and revises frames 1-3: 0.058% and 0.017 deg, the parameters as
// flexvo run writes them.
TEST(Odometry, PanSettlingStartsFromThePredictionWhenTheFrameJumped) {
  const BentStartRun b = run_bent_start(11, 12, 640, 360, 2);
  ASSERT_GT(b.true_params0_deg.minCoeff(), 0.5);  // the case: every parameter bent at frame 0
  EXPECT_LE(b.max_param_err_deg, 0.1);
  EXPECT_LE(b.ate_pct, 3.0);
  for (const auto& r : b.results) EXPECT_NE(r.status, OdometryStatus::kReinitialised);
}

// Issue 12: held-out paper-720p seed 15 (true pan +0.56 deg, tilt +0.59 deg at frame 0). Frame 2,
// tracked against the first keyframe before its pan settles, from a constant-velocity guess that
// frame 1's scale error made 50% too long, ran to a step of 1.2 mean scene depths: diverged, so
// lost, and the map re-initialised at the same wrong pan, five times in 12 frames. A diverged
// result now counts as lost before the further starts are tried (the finer-level retry and the
// hypotheses), so a frame re-initialises only if none of them holds. Measured at 640x360, 12
// frames: before, ATE 23.1% of path, 5 re-initialisations, the pan settled at -1.05 deg; after,
// 0.21%, none, settled at +0.577 deg (over 100 frames: 2.54% and 6 re-initialisations before,
// 0.29% and none after).
TEST(Odometry, ADivergedFrameTriesFurtherStartsBeforeItReinitialises) {
  // Rig parameter errors from frame 4 on: the settling frame (measured) and the frames after it
  // (the frames before report the calibration's pan until the settling revises them).
  const BentStartRun b = run_bent_start(15, 12, 640, 360, 4);
  ASSERT_GT(b.true_pan0_deg, 0.5);  // the case
  double settled = NAN;
  size_t settled_at = 0;
  for (size_t i = 0; i < b.results.size(); ++i) {
    EXPECT_NE(b.results[i].status, OdometryStatus::kReinitialised) << "frame " << i;
    if (b.results[i].counters.count("initial_pan_deg")) {
      settled = b.results[i].counters.at("initial_pan_deg");
      settled_at = i;
    }
  }
  EXPECT_LE(settled_at, 4u);
  EXPECT_NEAR(settled, b.true_pan0_deg, 0.1);
  EXPECT_LE(b.ate_pct, 1.0);
  EXPECT_LE(b.max_param_err_deg, 0.1);
}

// Issue 12: held-out paper-720p seed 20 (true pan +0.59 deg at frame 0). Its frame 2 jumped far
// from the constant-velocity prediction and the settling came there: every coarse candidate but the
// current pan's scored as implausible, and a fine walk bounded at 5 points stopped at +0.30 deg
// (the 100-frame run: ATE 7.4% of path); walked as far as initial_pan_range_deg, +0.554 deg
// (1.49%); with the settling frame's own result tracked again from the retry level, 0.60%
// (docs/decisions.md, "Initial pan"). Since frame 2 is doubtful where it explains the frame worse
// than its start (docs/decisions.md, "Standing still"), it is retried to the true step and the
// settling comes at frame 5, after four frames tracked 1.6 times too far against the first
// keyframe's pan: its candidates, tracked from the coarsest level, all ended 5-15 deg from their
// start at residuals of 10.4-11.4 and -0.53 deg won. A candidate turned that far is tracked again
// from the retry level: measured settled at +0.580 deg, the settling frame 0.006 m from the truth
// (100 frames: ATE 0.089% -> 0.033% of path). The sequence as rendered for 100 frames (a shorter
// render is another street), its first 6 frames run.
// paper-720p `seed` as rendered for 100 frames at 640x360 (a shorter render is another street),
// its first `frames` run with all+S and the defaults; the true pan at frame 0 in degrees.
struct Paper100Run {
  RunResult run;
  double true_pan0_deg = 0;
};
Paper100Run run_paper720p_100(uint32_t seed, size_t frames) {
  auto ds = open_dataset(render_paper720p(seed, 100, 640, 360));
  OdometryOptions o;
  o.pairs = "all+S";
  return {run_all(*ds, o, frames), ds->gt_rig_params(0)[1] * 180 / M_PI};
}

TEST(Odometry, PanSettlingRetriesCandidatesTurnedAwayFromTheirStart) {
  const auto [run, true_pan0] = run_paper720p_100(20, 6);
  ASSERT_GT(true_pan0, 0.55);  // the case
  double settled = NAN;
  size_t settled_at = 0;
  for (size_t i = 0; i < run.results.size(); ++i)
    if (run.results[i].counters.count("initial_pan_deg")) {
      settled = run.results[i].counters.at("initial_pan_deg");
      settled_at = i;
    }
  ASSERT_TRUE(std::isfinite(settled)) << "the settling ran";
  const double pos_err =
      (run.poses.est[settled_at].translation() - run.poses.gt[settled_at].translation()).norm();
  test::diagf("[ odometry ] seed 20 640x360: settled pan %.4f deg, true %.4f; settling frame %zu "
              "%.3f m from the truth\n", settled, true_pan0, settled_at, pos_err);
  EXPECT_NEAR(settled, true_pan0, 0.1);
  EXPECT_LE(pos_err, 0.05);
}

// Issue 12: the settled pan's error stays for the whole run (the keyframe depth carries it: the
// depth/pan ambiguity), and the first settling, from a frame about 0.12 mean scene depths from
// the first keyframe, is 0.03-0.05 deg off on several held-out paper-720p seeds (0.2 px of
// disparity at 640x360). The second look settles it again from a frame twice as far, tracked
// against the first settling's depth (docs/decisions.md, "Initial pan"). Seed 19 (true pan
// +0.51 deg at frame 0; the sequence as rendered for 100 frames, its first 14 run): measured
// first settling 0.026 deg below the truth, second look 0.0005 deg off (100 frames: ATE 0.453%
// -> 0.011% of path).
TEST(Odometry, TheSecondLookSettlesPanFromTwiceTheBaseline) {
  const auto [run, true_pan0] = run_paper720p_100(19, 14);
  ASSERT_GT(true_pan0, 0.5);  // the case
  double first = NAN, step = NAN;
  for (const auto& r : run.results) {
    if (r.counters.count("initial_pan_deg")) first = r.counters.at("initial_pan_deg");
    if (r.counters.count("initial_pan_second_deg")) step = r.counters.at("initial_pan_second_deg");
  }
  ASSERT_TRUE(std::isfinite(first) && std::isfinite(step)) << "both settlings ran";
  test::diagf("[ odometry ] seed 19 640x360: first settling %.4f deg, second look %.4f deg, "
              "true %.4f\n", first, first + step, true_pan0);
  EXPECT_LE(std::abs(first + step - true_pan0), 0.01);
  for (size_t i = 1; i < run.results.size(); ++i)
    EXPECT_EQ(run.results[i].status, OdometryStatus::kOk) << "frame " << i;
}

// The second look re-tracks the frames it revises, each from its pose after the first settling.
// Held-out paper-720p seed 34 (true pan -0.42 deg at frame 0): frame 6 re-tracked from 0.003 m off
// the truth (residual 4.69) into another basin 0.62 m off (residual 10.7), inside the rescaled
// bounds, while frames 5 and 7 re-tracked at 4.5 and 5.0 (100 frames: ATE 0.336% of path, a
// drift of 0.074%). A re-tracking whose residual is suspect against the frame's own result
// (suspect_rms_ratio) keeps that result: measured 0.035% of path over 100 frames. The sequence as
// rendered for 100 frames, its first 13 run (the second look at frame 11).
TEST(Odometry, TheSecondLookKeepsAFramesPoseWhereItsReTrackingIsSuspect) {
  const auto [run, true_pan0] = run_paper720p_100(34, 13);
  ASSERT_LT(true_pan0, -0.4);  // the case
  double step = NAN;
  for (const auto& r : run.results)
    if (r.counters.count("initial_pan_second_deg")) step = r.counters.at("initial_pan_second_deg");
  ASSERT_TRUE(std::isfinite(step)) << "the second look ran";
  double worst = 0;
  size_t at = 0;
  for (size_t i = 0; i < run.poses.est.size(); ++i) {
    const double e = (run.poses.est[i].translation() - run.poses.gt[i].translation()).norm();
    if (e > worst) worst = e, at = i;
  }
  test::diagf("[ odometry ] seed 34 640x360: worst frame %zu, %.3f m from the truth\n", at, worst);
  EXPECT_LE(worst, 0.05) << "frame " << at;
}

// Issue 12 (item 4): the settling replaces the first keyframe's depth with static stereo at the
// settled pan, and the frames tracked before it had updated the depth it replaced. Each of them,
// tracked again against the settled depth, now updates it with its revised pose, before the
// settling frame's own update. The demo's sequence (paper-720p seed 1, 640x360; its first frames
// are the same in a 12-frame render), settled at frame 6 after 5 provisional frames: the first
// keyframe's recall@3% 0.728 / 0.726 (cameras 0 / 1) with the settling frame's update alone,
// 0.842 / 0.853 with theirs (the 100-frame demo: the whole run's recall 0.858 -> 0.865).
TEST(Odometry, TheSettlingUpdatesTheKeyframeWithTheRevisedFrames) {
  auto ds = open_dataset(test::render_synth("odometry_paper720p_seed1_depth",
                                            test::synth_options("paper-720p", 12, 640, 360, 1)));
  ASSERT_TRUE(ds->has_gt_depth());
  struct Keep : OdometryObserver {
    std::vector<KeyframeEvent> keyframes;
    void on_keyframe(const KeyframeEvent& e) override { keyframes.push_back(e); }
  } keep;
  OdometryOptions o;
  o.pairs = "all+S";
  Odometry odo(test::context(), ds->rig(), o, &keep);
  size_t settled = 0;
  for (size_t i = 0; i < 8; ++i) {
    const OdometryResult r = odo.track(ds->frame(i));
    if (r.counters.count("initial_pan_deg")) settled = i;
  }
  odo.finish();
  ASSERT_GE(settled, 3u) << "the settling comes after provisional frames";
  ASSERT_FALSE(keep.keyframes.empty());
  const KeyframeEvent& k0 = keep.keyframes.front();
  ASSERT_EQ(k0.frame_index, 0);
  for (int c = 0; c < 2; ++c) {
    const DepthEval e =
        evaluate_depth(k0.inverse_depth[c], ds->gt_inverse_depth(0, c), k0.images[c]);
    test::diagf("[ odometry ] seed 1 640x360: first keyframe camera %d recall@3%% %.3f (settled "
                "at frame %zu)\n", c, e.recall[2], settled);
    EXPECT_GE(e.recall[2], 0.80) << "camera " << c;
  }
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// Issue 12: the frames tracked before the first keyframe's pan settles carry the old pan's depth
// scale (paper-720p seed 13, pan 0.60 deg at frame 0: 640x360, 100 frames, position errors of
// 0.105, 0.220, 0.345 m at frames 1-3 against 0.007 m from the settling frame on; ATE 0.239% of
// path, 0.073% with the revisions). They are provisional and the settling tracks them again; with
// the second look (initial_pan_second_distance) the first keyframe stays after the first
// settling, the frames tracked against it stay provisional, and the second look tracks them all
// again. Each frame before it appears once, in order, in a later result's `revised` (the
// keyframe's own frame first, with the settled pan; at most kMaxProvisionalFrames wait, an older
// one is listed as it stood), and every frame from the second look on is final. Measured at
// 320x180, 16 frames: first settling at frame 4, second look at frame 11, the provisional
// frames' RMS position error against the truth 0.118 m as tracked (frames 5-10 tracked against
// the first settling's depth), 0.014 m revised (one settling, frames 1-3: 0.214 and 0.006 m).
TEST(Odometry, TheSettlingRevisesTheFramesTrackedBeforeIt) {
  auto ds = open_dataset(render_paper720p(13, 16, 320, 180));
  OdometryOptions o;
  o.pairs = "all+S";
  const auto run = run_all(*ds, o);
  size_t first = 0, second = 0;
  for (size_t i = 1; i < run.results.size(); ++i) {
    if (!first && run.results[i].counters.count("initial_pan_deg")) first = i;
    if (!second && run.results[i].counters.count("initial_pan_second_deg")) second = i;
  }
  ASSERT_GE(first, 2u) << "the settling comes after at least one provisional frame";
  ASSERT_GT(second, first) << "the second look comes after the first settling";
  std::vector<int64_t> listed;
  for (size_t i = 0; i <= second; ++i)
    for (const auto& rv : run.results[i].revised) listed.push_back(rv.timestamp_ns);
  ASSERT_EQ(listed.size(), second);
  for (size_t i = 0; i < second; ++i) {
    EXPECT_TRUE(run.results[i].provisional) << "frame " << i;
    EXPECT_EQ(listed[i], ds->timestamp_ns(i)) << "listed in time order, each once";
  }
  const auto& revised = run.results[second].revised;
  ASSERT_FALSE(revised.empty());
  // The keyframe's own frame, where it waited for the second look: the map's origin stays, its
  // rig parameters become the settled keyframe's (0.60 deg true; the calibration reported it at
  // rest).
  EXPECT_EQ(run.results[0].rig_params[1], 0.0);
  if (revised[0].timestamp_ns == ds->timestamp_ns(0)) {
    EXPECT_TRUE(revised[0].world_from_rig.isApprox(run.results[0].world_from_rig, 0));
    const double pan0_err =
        std::abs(revised[0].rig_params[1] - ds->gt_rig_params(0)[1]) * 180 / M_PI;
    EXPECT_LE(pan0_err, 0.1);
  }
  double before = 0, after = 0;
  for (size_t i = 1; i < second; ++i) {
    const Eigen::Vector3d gt = run.poses.gt[i].translation();
    before += (run.reported[i].translation() - gt).squaredNorm();
    after += (run.poses.est[i].translation() - gt).squaredNorm();
  }
  before = std::sqrt(before / double(second - 1));
  after = std::sqrt(after / double(second - 1));
  test::diagf("[ odometry ] seed 13 320x180: settled at frame %zu, second look at frame %zu, "
              "provisional frames' RMS position error %.4f m as tracked, %.4f m revised\n", first,
              second, before, after);
  EXPECT_LE(after, 0.5 * before);
  for (size_t i = second; i < run.results.size(); ++i) {
    EXPECT_FALSE(run.results[i].provisional) << "frame " << i;
    if (i > second) {
      EXPECT_TRUE(run.results[i].revised.empty()) << "frame " << i;
    }
  }
}

// Issue 14 (soak): a rig parameter that runs away (beyond rig_prior.max_sigmas of rest) loses
// the frame, and the re-initialisation must not keep the runaway value, or the guard fires
// again at once (a 10,000-frame soak re-initialised 356 times in bursts). Made to happen here
// with a pan prior so tight (0.02 deg, 6 sigma = 0.12 deg) that seed 2's true pan (-0.34 deg),
// once settled at the first keyframe, counts as a runaway: every re-initialised frame starts
// from the calibration at rest with pan at rest and roll and tilt from its own static stereo.
TEST(Odometry, ARunawayRestartsFromTheFirstFrameCalibration) {
  auto ds = open_dataset(render_paper720p(2, 16, 320, 180));
  OdometryOptions o;
  o.pairs = "all+S";
  o.rig_prior.sigma_deg = "1,0.02,1";
  const auto run = run_all(*ds, o);
  int reinitialised = 0;
  for (size_t i = 1; i < run.results.size(); ++i) {
    const auto& r = run.results[i];
    if (r.status != OdometryStatus::kReinitialised) continue;
    ++reinitialised;
    const Eigen::VectorXd gt = ds->gt_rig_params(i);
    test::diagf("[ odometry ] frame %zu re-initialised: roll %.3f pan %.3f tilt %.3f deg "
                "(true %.3f %.3f %.3f)\n",
                i, r.rig_params[0] * 180 / M_PI, r.rig_params[1] * 180 / M_PI,
                r.rig_params[2] * 180 / M_PI, gt[0] * 180 / M_PI, gt[1] * 180 / M_PI,
                gt[2] * 180 / M_PI);
    EXPECT_EQ(r.rig_params[1], 0.0) << "frame " << i << ": pan restarts at rest";
    // The restart's roll and tilt are the first-frame calibration of this frame: what an
    // odometry started at this frame gives (that calibration's accuracy against the truth is
    // FirstFrameRigParametersFromStaticStereo's), not the diverged parameters.
    Odometry fresh(test::context(), ds->rig(), o);
    const Eigen::VectorXd cal = fresh.track(ds->frame(i)).rig_params;
    EXPECT_EQ(r.rig_params, cal) << "frame " << i;
  }
  EXPECT_GE(reinitialised, 1);  // the case happened
}

// Issue 12 item 2: a KITTI-like rig (full size) that starts in a 3 deg/frame turn at 1 m/frame,
// with the defaults (stereo3 on a rigid rig, as users run real KITTI). In its second turn the
// coarsest levels pulled a close constant-velocity guess into a 2 m step (truth 1 m) with an
// `ok` status (ATE 0.77%, a 2 m jump); the suspect-residual check and the retry from a finer
// level find the right basin (docs/decisions.md, "Wrong basins").
TEST(Odometry, StartsInATurnAtDrivingSpeed) {
  const auto dir = test::temp_dir("odometry_city_turn");
  synth::SynthOptions so;
  so.preset = "city-turn";
  so.write_depth = false;
  synth::write_sequence(so, dir);
  auto ds = open_dataset(dir);
  const OdometryOptions o = l2l_s();
  const auto run = run_all(*ds, o);
  const auto ev = evaluate_trajectory(run.poses);
  const double ate = 100 * ev.ate_m.rmse / ev.path_length_m;
  double worst = 0;
  for (size_t i = 1; i < run.poses.est.size(); ++i) {
    const Eigen::Isometry3d g = run.poses.gt[i - 1].inverse() * run.poses.gt[i];
    const Eigen::Isometry3d e = run.poses.est[i - 1].inverse() * run.poses.est[i];
    worst = std::max(worst, (g.inverse() * e).translation().norm());
  }
  test::diagf(
      "[ odometry ] city-turn 1241x376 60 frames: ATE %.3f%% of path, worst step error "
      "%.3f m\n",
      ate, worst);
  EXPECT_GT(ev.path_length_m, 55.0);
  EXPECT_LE(ate, 0.3);
  EXPECT_LT(worst, 0.1);
  for (size_t i = 1; i < run.results.size(); ++i)
    EXPECT_EQ(run.results[i].status, OdometryStatus::kOk) << "frame " << i;
}

// Issue 12: real KITTI 03 from frame 60, every second frame (a turn that tightens from 1 to 2
// deg per frame at 1 to 1.5 m per frame), with the defaults. The first keyframe's pan settles
// at frame 66; its result was tracked without the rig prior, and with L2L every rig parameter
// is a rotation of camera 0 that the rig's own rotation makes up for, so pan came out at
// -0.35 deg on this rigid rig and the trajectory at 3.6% of path (docs/decisions.md, "Initial
// pan"). Measured after the fix: at most 0.07 deg, ATE 0.84%.
TEST(Odometry, RealKittiInATurnKeepsTheRigAtRest) {
  FLEXVO_REQUIRE_DATA(dir, "kitti03_f0-98");
  auto ds = open_dataset(dir);
  ASSERT_GE(ds->size(), 77u);
  const OdometryOptions o = l2l_s();
  Odometry odo(test::context(), ds->rig(), o);
  AssociatedPoses poses;
  double worst_deg = 0;
  const size_t first = 60;
  for (size_t i = first; i <= 76; i += 2) {
    const OdometryResult r = odo.track(ds->frame(i));
    if (i > first) {
      EXPECT_EQ(r.status, OdometryStatus::kOk) << "frame " << i;
    }
    for (Eigen::Index k = 0; k < r.rig_params.size(); ++k)
      worst_deg = std::max(worst_deg, std::abs(r.rig_params[k]) * 180 / M_PI);
    poses.gt.push_back(ds->gt_world_from_rig(first).inverse() * ds->gt_world_from_rig(i));
    poses.est.push_back(r.world_from_rig);
    poses.timestamps_ns.push_back(ds->timestamp_ns(i));
  }
  poses.gt_count = poses.est_count = poses.gt.size();
  const auto ev = evaluate_trajectory(poses);
  const double ate = 100 * ev.ate_m.rmse / ev.path_length_m;
  test::diagf("[ odometry ] KITTI 03 frames 60-76 every 2nd: ATE %.3f%% of path, largest rig "
              "parameter %.3f deg\n", ate, worst_deg);
  EXPECT_GT(ev.path_length_m, 4.0);
  EXPECT_LE(worst_deg, 0.1);  // issue 12: a rigid rig's parameters within 0.1 deg of rest
  EXPECT_LE(ate, 2.0);
}

// Tracks frames first, first + stride, ... up to last of ds with o, expects every frame after
// the first ok, and returns the worst error of a step's position against the truth's step.
double worst_step_error(const Dataset& ds, const OdometryOptions& o, size_t first, size_t last,
                        size_t stride) {
  Odometry odo(test::context(), ds.rig(), o);
  Eigen::Isometry3d prev_est = Eigen::Isometry3d::Identity();
  double worst = 0;
  for (size_t i = first; i <= last; i += stride) {
    const OdometryResult r = odo.track(ds.frame(i));
    if (i > first) {
      EXPECT_EQ(r.status, OdometryStatus::kOk) << "frame " << i;
      const Eigen::Isometry3d g = ds.gt_world_from_rig(i - stride).inverse() * ds.gt_world_from_rig(i);
      const Eigen::Isometry3d e = prev_est.inverse() * r.world_from_rig;
      worst = std::max(worst, (g.inverse() * e).translation().norm());
    }
    prev_est = r.world_from_rig;
  }
  return worst;
}

// Real KITTI `name` every `stride`-th frame from `first` to `last`, L2L+S with the defaults:
// every frame ok and no step's position further than `bound` m from the truth's.
void expect_fast_start(const std::string& name, size_t first, size_t last, size_t stride,
                       double bound) {
  FLEXVO_REQUIRE_DATA(dir, name);
  auto ds = open_dataset(dir);
  const double worst = worst_step_error(*ds, l2l_s(), first, last, stride);
  test::diagf("[ odometry ] %s frames %zu-%zu every %zu: worst step error %.3f m\n", name.c_str(),
              first, last, stride, worst);
  EXPECT_LT(worst, bound);
}

// Real KITTI 06 with a stop put in: frames 0-8, then frame 8 six more times (each copy with its
// own sensor noise, sigma 1.5), then frames 9-16, 0.1 s apart, L2L+S with the defaults. While
// the rig stands the residuals fall to the noise, and the first steps after the stop were far
// above that reference: each was suspect and kept the zero-motion prediction, so the rig stood
// on while the car drove off (worst step error 5.9 m, five frames weak; the whole of KITTI 06
// with a stop of eight frames: ATE 0.061 -> 1.44 m). A suspect result that explains the frame better than the
// prediction is kept, and the reference starts again from it (docs/decisions.md, "Standing
// still").
// Runs ds's frames in `order`, `dt_s` apart, with the options `o`; a frame that repeats the one
// before it is a stop and gets its own sensor noise (sigma 1.5, rounded and clamped to 0..255).
// Every frame after the first must be neither lost nor re-initialised. Returns the worst step's
// position error against the truth's, over the poses as finally reported (a frame's own result,
// or its revision by a later frame: OdometryResult::revised), the number of weak frames and the
// last result.
struct RunWithStops {
  double worst = 0;
  int weak = 0;
  OdometryResult last;
};
RunWithStops run_with_stops(const Dataset& ds, const std::vector<size_t>& order,
                            const OdometryOptions& o, double dt_s) {
  Odometry odo(test::context(), ds.rig(), o);
  cv::RNG rng(12);
  RunWithStops run;
  std::map<int64_t, Eigen::Isometry3d> est;  // by timestamp
  std::vector<int64_t> times;
  for (size_t n = 0; n < order.size(); ++n) {
    FrameBundle b = ds.frame(order[n]);
    b.index = static_cast<int>(n);
    b.timestamp_ns = static_cast<int64_t>(std::llround(double(n) * dt_s * 1e9));
    times.push_back(b.timestamp_ns);
    if (n > 0 && order[n] == order[n - 1])
      for (auto& im : b.images) {
        cv::Mat noise(im.size(), CV_32F), f;
        rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.5);
        im.convertTo(f, CV_32F);
        cv::Mat out;
        cv::Mat(f + noise).convertTo(out, CV_8U);  // rounded and clamped to 0..255
        im = out;
      }
    run.last = odo.track(b);
    for (const auto& rev : run.last.revised) est[rev.timestamp_ns] = rev.world_from_rig;
    est[b.timestamp_ns] = run.last.world_from_rig;
    if (n > 0) {
      EXPECT_NE(run.last.status, OdometryStatus::kLost) << "frame " << n;
      EXPECT_NE(run.last.status, OdometryStatus::kReinitialised) << "frame " << n;
      run.weak += run.last.status == OdometryStatus::kWeak;
    }
  }
  for (size_t n = 1; n < order.size(); ++n) {
    const Eigen::Isometry3d g =
        ds.gt_world_from_rig(order[n - 1]).inverse() * ds.gt_world_from_rig(order[n]);
    const Eigen::Isometry3d e = est.at(times[n - 1]).inverse() * est.at(times[n]);
    run.worst = std::max(run.worst, (g.inverse() * e).translation().norm());
  }
  return run;
}

TEST(Odometry, RealKitti06DrivesOffAfterAStop) {
  FLEXVO_REQUIRE_DATA(dir, "kitti06_f0-50");
  auto ds = open_dataset(dir);
  std::vector<size_t> order;
  for (size_t i = 0; i <= 8; ++i) order.push_back(i);
  for (int k = 0; k < 6; ++k) order.push_back(8);
  for (size_t i = 9; i <= 16; ++i) order.push_back(i);
  const RunWithStops run = run_with_stops(*ds, order, l2l_s(), 0.1);
  test::diagf("[ odometry ] KITTI 06 with a stop of 6 frames: worst step error %.3f m, %d weak\n",
              run.worst, run.weak);
  EXPECT_LT(run.worst, 0.15);
  EXPECT_LE(run.weak, 1);  // the first step after the stop, suspect against the standing residuals
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// A flexing rig that stands still for its first ten frames, bent at rest by +0.59 deg of pan
// (paper-720p seed 20, all+S, the defaults; frame 0 repeated with sensor noise, then frames
// 1-N). While it stands no pair sees pan (every pair is static stereo). Three things went wrong
// (docs/decisions.md, "Standing still"): a standing frame, tracked from zero motion, converged
// through the coarsest levels to a step of decimetres and degrees that zero motion explained far
// better (seed 11: residual 11.0 against 2.7); the pan settling, once the rig drove off, tracked
// every candidate from the coarsest level, where all of them, started at the tracked motion,
// turned 5-15 deg away and the truth's scored no better than the rest (settled -0.53 deg, the
// wrong side); and the frames before the settling, re-tracked from the coarsest level, were
// refused and kept their old-pan poses. The 100-frame run: ATE 22.3% -> 0.029% of path.
TEST(Odometry, BentRigStandingStillFirstSettlesPanOnceItDrivesOff) {
  synth::SynthOptions so = test::synth_options("paper-720p", 24, 320, 180, 20);
  so.write_depth = false;
  auto ds = open_dataset(test::render_synth("odometry_bent_standing", so));
  std::vector<size_t> order(10, 0);
  for (size_t i = 1; i < ds->size(); ++i) order.push_back(i);
  OdometryOptions o;
  o.pairs = "all+S";
  const RunWithStops run = run_with_stops(*ds, order, o, 1.0 / 30);
  const int ip = 1;  // stereo3: roll, pan, tilt
  const double pan_err =
      std::abs(run.last.rig_params[ip] - ds->gt_rig_params(order.back())[ip]) * 180.0 / M_PI;
  test::diagf("[ odometry ] paper-720p seed 20 standing 10 frames first: worst step error %.3f m, "
              "%d weak, pan error at the end %.3f deg\n", run.worst, run.weak, pan_err);
  EXPECT_LT(run.worst, 0.03);  // steps of 0.17 m
  EXPECT_LE(run.weak, 1);      // the first step after standing, suspect against standing residuals
  EXPECT_LT(pan_err, 0.1);
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// Issue 12: real KITTI 03 every second frame from its start (1.9 m per frame from a zero-motion
// guess, the first frame of a map has no velocity). From the coarsest level (38x11 px) the
// first frame converged backwards, to a 10 m step reported `ok`, and the next frame was lost;
// from the next finer level as well, the better of the two is the true 1.9 m (docs/decisions.md,
// "Wrong basins").
TEST(Odometry, RealKittiAtTwiceTheSpeedFromTheStart) {
  expect_fast_start("kitti03_f0-98", 0, 6, 2, 0.15);
}

// Cameras with their own auto-exposure: paper-720p seed 1 rendered with `--exposure 0.2` (each
// camera's gain and offset swing by up to 20% and 4 intensity units over seconds, in different
// rhythms: the two cameras' gains differ by up to 40%). The mapper's searches fit each pair's
// affine brightness (docs/decisions.md, "Brightness of the search pairs"). Measured at 320x180,
// 40 frames, defaults: ATE 0.30% of path, the largest pan error from frame 10 0.031 deg; without
// the fit (`mapper.fit_brightness: false`, `flexvo run`) 23.9% of path, pan 2.6 deg RMSE and
// recall@3% 0.001.
TEST(Odometry, CamerasWithTheirOwnExposure) {
  synth::SynthOptions so = test::synth_options("paper-720p", 40, 320, 180, 1);
  so.exposure = 0.2;
  so.write_depth = false;
  auto ds = open_dataset(test::render_synth("odometry_paper720p_exposure", so));
  OdometryOptions o;
  o.pairs = "all+S";
  const auto run = run_all(*ds, o);
  const auto ev = evaluate_trajectory(run.poses);
  const double ate_pct = 100 * ev.ate_m.rmse / ev.path_length_m;
  double max_pan_err = 0;
  for (size_t i = 10; i < ds->size(); ++i)
    max_pan_err = std::max(max_pan_err, std::abs(run.results[i].rig_params[1] -
                                                 ds->gt_rig_params(i)[1]) * 180 / M_PI);
  test::diagf("[ odometry ] paper-720p seed 1 320x180 40 frames, exposure 0.2: ATE %.3f%% of path, "
              "max pan error %.4f deg from frame 10\n", ate_pct, max_pan_err);
  EXPECT_LE(ate_pct, 0.7);
  EXPECT_LE(max_pan_err, 0.06);
  for (const auto& r : run.results) EXPECT_NE(r.status, OdometryStatus::kReinitialised);
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// street-drive rendered at 5 Hz (1.8-2.1 m per frame, a flexing stereo rig, all+S, defaults).
// Frame 3 converged to a wrong basin and was reported ok (at 640x360 a 1.02 m step where the
// truth is 1.96 m, at residual 12.4 against 5.7 and 4.5 on frames 1 and 2; here, at 320x180,
// 0.66 m): the suspect test wanted three earlier residuals. It now has a reference from two
// (the larger of them), and the retry finds the true step (docs/decisions.md, "Wrong basins";
// the 640x360 100-frame run: ATE 0.386% -> 0.222% of path). A render of fewer frames has other
// images (and tracks frame 3 right either way), so all 100 are rendered (5 s) and 6 run.
// The worst step error of street-drive as `so` renders it (without depth), all+S with the
// defaults, over frames 0..last.
double street_worst_step(const std::string& name, synth::SynthOptions so, size_t last) {
  so.write_depth = false;
  auto ds = open_dataset(test::render_synth(name, so));
  OdometryOptions o;
  o.pairs = "all+S";
  const double worst = worst_step_error(*ds, o, 0, last, 1);
  test::diagf("[ odometry ] %s, frames 0-%zu: worst step error %.3f m\n", name.c_str(), last, worst);
  return worst;
}

TEST(Odometry, StreetAtFiveHertzCatchesAWrongBasinAtTheThirdFrame) {
  synth::SynthOptions so = test::synth_options("street-drive", 100, 320, 180, 1);
  so.fps = 5;
  EXPECT_LT(street_worst_step("odometry_street_5hz", so, 5), 0.1);
}

// Held-out street-drive seed 11 at 12 m/s (1.2 m per frame), bent by 0.64 deg of pan at frame 0.
// Frame 1 has no velocity: tracked from zero motion it ended 19.5 deg turned and 5.8 m backwards
// at a residual (9.8) no lower than the feature start's (10.0, 0.8 deg), the pan settling's
// candidates all started from there, and it kept +2.18 deg. A direct result more than 5 deg from
// the corners' PnP now gives way to the feature start's. Then frame 2 ran to 6.5 m from the
// predicted 2.4 m step at residual 10.8 (frame 1: 4.8), a map's second frame that no residual
// reference can call suspect; a result far from the prediction now gets the alternatives too
// (docs/decisions.md, "Held-out street drives"; the 100-frame run: ATE 16.2% -> 0.097% of path). A
// render of fewer frames or at 320x180 has other images and tracks these frames right either
// way, so all 100 are rendered at 640x360 and 5 run.
TEST(Odometry, FastBentStreetFirstFramesFollowThePnPAndThePrediction) {
  synth::SynthOptions so = test::synth_options("street-drive", 100, 640, 360, 11);
  so.speed = 12.0;
  EXPECT_LT(street_worst_step("odometry_street_12ms", so, 4), 0.1);
}

// Real KITTI 03 every third frame from its start (2.8 m per frame, the first frame of a map has
// no velocity): from either start level the zero-motion guess was lost at frame 3 and the map
// re-initialised there (the whole run: ATE 0.498 m, drift 4.3%). The start from corners matched
// to the first keyframe (docs/decisions.md, "Feature start") tracks it to the true step.
TEST(Odometry, RealKittiAtThreeTimesTheSpeedFromTheStart) {
  expect_fast_start("kitti03_f0-98", 0, 9, 3, 0.15);
}

// Real KITTI 06 every fourth frame from its start (4.9 m per frame): the feature start's first
// frame had 225 matches and 43 inliers (19%); a gate of a fifth of the matches refused it and the
// map re-initialised at frames 4 and 8 (the whole run: ATE 2.68 m). A tenth lets the start be
// tracked (the whole run 0.122 m, none re-initialised; docs/decisions.md, "Feature start").
// Its pan settles at frame 4, where the pan settling's wide scan found a coarse error of 11.6 at
// -3.0 deg against 13.0 at rest on this rigid rig; taken unconfirmed, the whole run ended at
// ATE 12.6 m. The searched depth at -3.0 deg tracks at 18.0, so it is refused ("Rigs bent
// beyond the range").
TEST(Odometry, RealKitti06AtFourTimesTheSpeedFromTheStart) {
  expect_fast_start("kitti06_f0-50", 0, 12, 4, 0.2);
}

// Real KITTI 06 every third frame from frame 15 (3.6 m per frame): of 1000 corners per image,
// 165 cross-checked matches held 19 RANSAC inliers at 2 px, below the gate, so the first frame
// had no feature start and converged to a 5.2 m step reported ok; the pan settling then matched
// that scale with a pan of 0.93 deg on this rigid rig (the whole run: ATE 9.8 m, drift 103%). With
// 2000 corners, matches that pass Lowe's ratio test both ways and a 4 px bound: 98 matches, 84
// inliers, the true step (the whole run 0.076 m; docs/decisions.md, "Feature start").
TEST(Odometry, RealKitti06EveryThirdFrameFromFrame15) {
  expect_fast_start("kitti06_f0-50", 15, 27, 3, 0.2);
}

// The same every fourth frame from frame 3 (4.8 m per frame): the first frame was lost from
// every direct start and had no usable feature start (at 4 px the cross-checked matches put it
// 1.1 m to the side, 37 inliers of 196), so the map re-initialised there (ATE 1.27 m); with the
// ratio test, 69 inliers of 92 and the true step (0.123 m).
TEST(Odometry, RealKitti06EveryFourthFrameFromFrame3) {
  expect_fast_start("kitti06_f0-50", 3, 15, 4, 0.2);
}

// Issue 7 target: real EuRoC V1_01 (raw radial-tangential images, undistorted inside), the
// drone stands still: the estimate moves less than 1 cm and 0.2 degrees over the 40 frames.
TEST(Odometry, EurocStaticStaysStill) {
  FLEXVO_REQUIRE_DATA(dir, "euroc_v101_static");
  auto ds = open_dataset(dir);
  ASSERT_EQ(ds->size(), 40u);
  const OdometryOptions o = l2l_s("rigid");
  Odometry odo(test::context(), ds->rig(), o);
  double max_t = 0, max_r = 0;
  Eigen::Isometry3d first = Eigen::Isometry3d::Identity();
  for (size_t i = 0; i < ds->size(); ++i) {
    const auto r = odo.track(ds->frame(i));
    if (i == 0) first = r.world_from_rig;
    const Eigen::Isometry3d d = first.inverse() * r.world_from_rig;
    max_t = std::max(max_t, d.translation().norm());
    max_r = std::max(max_r, Eigen::AngleAxisd(d.rotation()).angle() * 180 / M_PI);
    EXPECT_NE(r.status, OdometryStatus::kReinitialised) << "frame " << i;
  }
  test::diag() << "EuRoC static: max translation " << max_t * 1000 << " mm, max rotation " << max_r
               << " deg\n";
  EXPECT_LT(max_t, 0.01);
  EXPECT_LT(max_r, 0.2);
}

// The first frame's rig parameters come from the static pairs' epipolar geometry
// (calibrate_first_frame): paper-720p is already bent at frame 0 (roll -0.42, tilt 0.53 deg).
TEST(Odometry, FirstFrameRigParametersFromStaticStereo) {
  auto ds = open_dataset(test::render_synth("odometry_first_frame", "paper-720p", 1, 640, 360));
  ASSERT_EQ(ds->gt_rig_model(), "stereo3");
  OdometryOptions o;
  o.rig_model = "stereo3";
  Odometry odo(test::context(), ds->rig(), o);
  const auto r = odo.track(ds->frame(0));
  const Eigen::VectorXd gt = ds->gt_rig_params(0);
  const auto names = odo.rig_model().param_names();
  ASSERT_EQ(r.rig_params.size(), gt.size());
  for (int i = 0; i < gt.size(); ++i) {
    const double err = std::abs(r.rig_params[i] - gt[i]) * 180 / M_PI;
    test::diag() << names[i] << ": estimated " << r.rig_params[i] * 180 / M_PI << " deg, true "
                 << gt[i] * 180 / M_PI << " deg\n";
    if (names[i] == "pan") continue;  // kept at the calibration: static stereo cannot see it
    EXPECT_LT(err, 0.05) << names[i];
  }
  // Without the calibration the rest parameters are used, far from the truth.
  o.calibrate_first_frame = false;
  Odometry rest(test::context(), ds->rig(), o);
  EXPECT_EQ(rest.track(ds->frame(0)).rig_params.norm(), 0.0);
}

// A rig bent further than the matcher's band reaches: held-out flex-3deg seed 1 at its 512x512
// (roll -2.23, tilt 2.66 deg at frame 0, about 12 px across the epipolar lines at its focal
// length of 256 px, the band +-12 px). Matched once about the rest lines, the fit came out at
// roll -1.52, tilt 2.11 (70 matches): the band clipped the matches where the lines moved most.
// Matched again about the fitted lines: roll -2.25, tilt 2.66 (103 matches; the 301-frame loop's
// gap 0.73% -> 0.16% of path; docs/decisions.md, "First-frame calibration").
TEST(Odometry, FirstFrameCalibrationMatchesAgainAboutAFarBentRig) {
  auto ds = open_dataset(
      test::render_synth("odometry_first_frame_flex512", "flex-3deg", 1, 512, 512, 1));
  const Eigen::VectorXd gt = ds->gt_rig_params(0);
  ASSERT_GT(std::abs(gt[2]) * 180 / M_PI, 2.5);  // the case: tilt beyond 2.5 deg
  OdometryOptions o;
  o.pairs = "all+S";
  Odometry odo(test::context(), ds->rig(), o);
  const auto r = odo.track(ds->frame(0));
  const auto names = odo.rig_model().param_names();
  for (int i = 0; i < gt.size(); ++i) {
    test::diag() << names[i] << ": estimated " << r.rig_params[i] * 180 / M_PI << " deg, true "
                 << gt[i] * 180 / M_PI << " deg\n";
    if (names[i] == "pan") continue;
    EXPECT_LT(std::abs(r.rig_params[i] - gt[i]) * 180 / M_PI, 0.1) << names[i];
  }
}

TEST(Odometry, RejectsTimestampsOutOfOrder) {
  auto ds = open_dataset(render_kitti_like(3));
  Odometry odo(test::context(), ds->rig(), OdometryOptions{});
  odo.track(ds->frame(1));
  EXPECT_TRUE(test::error_contains([&] { odo.track(ds->frame(0)); },
                                   {"is not after the previous frame's"}));
}

TEST(Odometry, RejectsImagesThatDoNotMatchTheCalibration) {
  auto ds = open_dataset(render_kitti_like(2));
  Odometry odo(test::context(), ds->rig(), OdometryOptions{});
  auto bundle = ds->frame(0);
  bundle.images[1] = cv::Mat(10, 10, CV_8UC1, cv::Scalar(0));
  FLEXVO_EXPECT_ERROR(
      odo.track(bundle),
      "camera 1: image is 10x10 (type 0), expected 8-bit grey 620x188 as in the calibration");
  bundle.images.pop_back();
  FLEXVO_EXPECT_ERROR(odo.track(bundle), "frame 0: 1 image(s) for a rig of 2 camera(s)");
}

TEST(Odometry, RejectsBadOptionsAndPairs) {
  auto ds = open_dataset(render_kitti_like(2));
  OdometryOptions o;
  o.pairs = "0-2";
  FLEXVO_EXPECT_ERROR(Odometry odo(test::context(), ds->rig(), o),
                      "tracking_pairs: '0-2' names camera 2 but the rig has 2 camera(s) (0..1)");
  const std::vector<std::pair<std::function<void(OdometryOptions&)>, std::string>> bad = {
      {[](OdometryOptions& x) { x.keyframe.min_valid_share = 1.5; },
       "options: keyframe.min_valid_share: expected a number in [0, 1], found 1.5"},
      {[](OdometryOptions& x) { x.keyframe.rms_ratio = 0.9; },
       "options: keyframe.rms_ratio: expected 0 (off) or a ratio > 1, found 0.9"},
      {[](OdometryOptions& x) { x.keyframe.first_distance = 0; },
       "options: keyframe.first_distance: expected a positive number, found 0"},
      {[](OdometryOptions& x) { x.keyframe.min_frames = 0; },
       "options: keyframe.min_frames: expected an integer >= 1, found 0"},
      {[](OdometryOptions& x) { x.keyframe.far_distance = -1; },
       "options: keyframe.far_distance: expected a positive number, found -1"},
      {[](OdometryOptions& x) { x.keyframe.far_angle_deg = NAN; },
       "options: keyframe.far_angle_deg: expected a positive number, found nan"},
      {[](OdometryOptions& x) { x.suspect_rms_ratio = INFINITY; },
       "options: suspect_rms_ratio: expected 0 (off) or a ratio > 1, found inf"},
      {[](OdometryOptions& x) { x.initial_pan_wide_deg = NAN; },
       "options: initial_pan_wide_deg: expected degrees in [0, 10] (0: off), found nan"},
      {[](OdometryOptions& x) { x.initial_pan_wide_share = 1.5; },
       "options: initial_pan_wide_share: expected a ratio in [0, 1], found 1.5"},
  };
  for (const auto& [set, message] : bad) {
    o = {};
    set(o);
    FLEXVO_EXPECT_ERROR(Odometry odo(test::context(), ds->rig(), o), message);
  }
  o = {};
  FLEXVO_EXPECT_ERROR(o.set("tracker.huber_k", "abc", "--set"),
                      "--set: tracker.huber_k: expected a number, found 'abc'");
}

TEST(Odometry, OptionsYamlRoundTripAndUnknownKeys) {
  const auto dir = test::temp_dir("odometry_options");
  {
    std::ofstream f(dir / "good.yaml");
    f << "rig_model: stereo3\npairs: L2L+S\nkeyframe: {distance: 0.2}\ntracker:\n  huber_k: 2\n";
  }
  const auto o = OdometryOptions::from_yaml(dir / "good.yaml");
  EXPECT_EQ(o.rig_model, "stereo3");
  EXPECT_EQ(o.pairs, "L2L+S");
  EXPECT_DOUBLE_EQ(o.keyframe.distance, 0.2);
  EXPECT_DOUBLE_EQ(o.tracker.huber_k, 2.0);
  {
    std::ofstream f(dir / "bad.yaml");
    f << "keyframe:\n  distanse: 0.2\n";
  }
  FLEXVO_EXPECT_ERROR(OdometryOptions::from_yaml(dir / "bad.yaml"),
                      (dir / "bad.yaml").string() +
                          ": unknown option 'keyframe.distanse' (known in keyframe.: distance, "
                          "first_distance, min_frames, far_distance, far_angle_deg, rms_ratio, angle_deg, "
                          "min_valid_share, max_frames)");
  {
    std::ofstream f(dir / "range.yaml");
    f << "pyramid_levels: 12\n";
  }
  FLEXVO_EXPECT_ERROR(
      OdometryOptions::from_yaml(dir / "range.yaml"),
      (dir / "range.yaml").string() + ": pyramid_levels: expected an integer in [1, 8], found 12");
}

}  // namespace
}  // namespace flexvo
