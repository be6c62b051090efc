// Synthetic sequences: synth-then-read round trip, determinism by seed, and ground-truth
// consistency (warping with true depth, poses and flexed cam_from_rig reproduces the images).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "rigs/rig_model.h"
#include "runtime/error.h"
#include "support/synth_support.h"
#include "support/test_support.h"
#include "vo/io/dataset.h"
#include "vo/synth/synth.h"
#include "vo/synth/synth_motion.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

fs::path render(const std::string& name, const synth::SynthOptions& o) {
  return test::render_synth(name, o);
}

synth::SynthOptions small(const std::string& preset, int frames, int w, int h, uint64_t seed = 1) {
  return test::synth_options(preset, frames, w, h, seed);
}

float bilinear(const cv::Mat& img, double u, double v) {
  const int x = static_cast<int>(std::floor(u)), y = static_cast<int>(std::floor(v));
  const double a = u - x, b = v - y;
  auto at = [&](int yy, int xx) { return static_cast<double>(img.at<uint8_t>(yy, xx)); };
  return static_cast<float>((1 - b) * ((1 - a) * at(y, x) + a * at(y, x + 1)) +
                            b * ((1 - a) * at(y + 1, x) + a * at(y + 1, x + 1)));
}

struct WarpStats {
  double median_abs_error = 1e9;
  int pixels = 0;
};

// Warps (frame i, camera ci) into (frame j, camera cj) with the ground truth and compares
// intensities where the point is visible in both (warped depth agrees with the target's).
WarpStats warp_error(const Dataset& ds, size_t i, int ci, size_t j, int cj) {
  const auto& src_cal = ds.rig().cameras[ci];
  const auto& dst_cal = ds.rig().cameras[cj];
  const cv::Mat src = ds.frame(i).images[ci], dst = ds.frame(j).images[cj];
  const cv::Mat src_inv = ds.gt_inverse_depth(i, ci), dst_inv = ds.gt_inverse_depth(j, cj);
  const Eigen::Isometry3d world_from_src =
      ds.gt_world_from_rig(i) * ds.gt_cam_from_rig(i, ci).inverse();
  const Eigen::Isometry3d world_from_dst =
      ds.gt_world_from_rig(j) * ds.gt_cam_from_rig(j, cj).inverse();
  const Eigen::Isometry3d dst_from_src = world_from_dst.inverse() * world_from_src;
  std::vector<double> errors;
  for (int y = 0; y < src.rows; ++y)
    for (int x = 0; x < src.cols; ++x) {
      const float inv = src_inv.at<float>(y, x);
      if (!std::isfinite(inv) || inv <= 0) continue;
      const double z = 1.0 / inv;
      const Eigen::Vector3d p =
          dst_from_src *
          Eigen::Vector3d((x - src_cal.cx) / src_cal.fx * z, (y - src_cal.cy) / src_cal.fy * z, z);
      if (p.z() <= 0.05) continue;
      const double u = dst_cal.fx * p.x() / p.z() + dst_cal.cx,
                   v = dst_cal.fy * p.y() / p.z() + dst_cal.cy;
      if (u < 0 || v < 0 || u > dst.cols - 2 || v > dst.rows - 2) continue;
      const float target_inv =
          dst_inv.at<float>(static_cast<int>(std::lround(v)), static_cast<int>(std::lround(u)));
      if (!std::isfinite(target_inv) || std::abs(target_inv * p.z() - 1.0) > 0.01)
        continue;  // occluded
      errors.push_back(std::abs(src.at<uint8_t>(y, x) - bilinear(dst, u, v)));
    }
  WarpStats s;
  s.pixels = static_cast<int>(errors.size());
  if (errors.empty()) return s;
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  s.median_abs_error = errors[errors.size() / 2];
  return s;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Synth, PresetsListed) {
  const auto presets = synth::list_presets();
  std::vector<std::string> names;
  for (const auto& p : presets) names.push_back(p.name);
  for (const char* n : {"paper-720p", "flex-3deg", "kitti-like", "ladybug6", "mono"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  const auto plan = synth::make_plan(synth::SynthOptions{});
  EXPECT_EQ(plan.rig.cameras[0].width, 1280);
  EXPECT_EQ(plan.rig.cameras[0].height, 720);
  EXPECT_NEAR(plan.rig.cameras[0].fx, 640.0, 1e-9);  // 90 degree HFOV
  EXPECT_GE(plan.frames, 200);
  EXPECT_EQ(plan.rig_model, "stereo3");
}

TEST(Synth, BadOptions) {
  synth::SynthOptions o;
  o.preset = "nope";
  EXPECT_TRUE(test::error_contains([&] { synth::make_plan(o); }, {"unknown preset 'nope'"}));
  o.preset = "mono";
  o.flex_deg = 1.0;
  EXPECT_THROW(synth::make_plan(o), Error);
  o = {};
  o.frames = 0;
  EXPECT_THROW(synth::make_plan(o), Error);
}

// Motion is smooth and small per frame, as VO at 10-30 Hz needs; loops close exactly.
TEST(Synth, MotionPerFrameAndLoopClosure) {
  for (const char* preset : {"paper-720p", "flex-3deg", "kitti-like", "ladybug6", "mono"}) {  // gentle presets
    synth::SynthOptions o;
    o.preset = preset;
    o.width = 16;
    o.height = 16;
    o.write_depth = false;
    const fs::path dir = render(std::string("synth_motion_") + preset, o);
    auto ds = open_dataset(dir);
    ASSERT_GE(ds->size(), 200u) << preset;
    double max_t = 0, max_r = 0;
    for (size_t i = 1; i < ds->size(); ++i) {
      const Eigen::Isometry3d d = ds->gt_world_from_rig(i - 1).inverse() * ds->gt_world_from_rig(i);
      max_t = std::max(max_t, d.translation().norm());
      max_r = std::max(max_r, Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI);
    }
    test::diag() << "[" << preset << "] " << ds->size() << " frames, max per frame " << max_t
                 << " m, " << max_r << " deg\n";
    EXPECT_LT(max_t, 0.3) << preset;
    EXPECT_LT(max_r, 1.5) << preset;
    EXPECT_GT(max_t, 0.01) << preset;
    if (std::string(preset) == "flex-3deg" || std::string(preset) == "ladybug6") {
      EXPECT_TRUE(ds->gt_world_from_rig(ds->size() - 1).isApprox(ds->gt_world_from_rig(0), 1e-12))
          << preset;
    }
  }
}

// The driving-speed presets move as cars do at 10 Hz: about 1 m per frame; city-turn turns at
// 3 deg per frame from its first frame. --speed and --fps scale the motion per frame.
TEST(Synth, DrivingSpeedPresetsAndSpeedOptions) {
  auto per_frame = [](const fs::path& dir, size_t i) {
    auto ds = open_dataset(dir);
    const Eigen::Isometry3d d = ds->gt_world_from_rig(i - 1).inverse() * ds->gt_world_from_rig(i);
    return std::pair<double, double>(d.translation().norm(),
                                     Eigen::AngleAxisd(d.linear()).angle() * 180 / M_PI);
  };
  synth::SynthOptions o = small("street-drive", 12, 16, 16);
  o.write_depth = false;
  const auto drive = per_frame(render("synth_drive", o), 1);
  EXPECT_GT(drive.first, 0.8);
  EXPECT_LT(drive.first, 1.1);
  o.speed = 4.5;  // half the preset's speed
  const auto slow = per_frame(render("synth_drive_slow", o), 1);
  EXPECT_NEAR(slow.first, 0.5 * drive.first, 0.02);
  o.speed.reset();
  o.fps = 20;  // twice the frame rate: half the motion per frame
  const auto fast = per_frame(render("synth_drive_fps", o), 1);
  EXPECT_NEAR(fast.first, 0.5 * drive.first, 0.02);
  EXPECT_DOUBLE_EQ(synth::make_plan(o).fps, 20.0);

  synth::SynthOptions t = small("city-turn", 3, 16, 16);
  t.write_depth = false;
  const fs::path turn = render("synth_city_turn", t);
  const auto first = per_frame(turn, 1);
  EXPECT_NEAR(first.first, 1.0, 0.05);
  EXPECT_NEAR(first.second, 3.0, 0.1);
  EXPECT_EQ(synth::make_plan(t).rig_model, "rigid");
  EXPECT_TRUE(fs::exists(turn / "calib.txt"));

  synth::SynthOptions bad = small("flex-3deg", 3, 16, 16);
  bad.speed = 2;
  EXPECT_EQ(test::error_of([&] { synth::make_plan(bad); }),
            "--speed: preset 'flex-3deg' is a closed loop through a room; its "
            "speed follows from --fps");
  bad = small("street-drive", 3, 16, 16);
  bad.speed = 0;
  EXPECT_EQ(test::error_of([&] { synth::make_plan(bad); }),
            "--speed: expected metres per second in (0, 60], found 0");
  bad.speed.reset();
  bad.fps = std::nan("");
  EXPECT_EQ(test::error_of([&] { synth::make_plan(bad); }),
            "--fps: expected frames per second in [1, 1000], found nan");
}

TEST(Synth, RoundTripThroughReader) {
  const fs::path dir = render("synth_roundtrip", small("paper-720p", 3, 96, 54));
  auto ds = open_dataset(dir);
  EXPECT_EQ(ds->format(), DatasetFormat::kSynth);
  ASSERT_EQ(ds->size(), 3u);
  ASSERT_EQ(ds->rig().num_cameras(), 2);
  EXPECT_EQ(ds->timestamp_ns(1), 33333333);
  const FrameBundle b = ds->frame(2);
  ASSERT_EQ(b.images.size(), 2u);
  EXPECT_EQ(b.images[1].cols, 96);
  EXPECT_EQ(b.images[1].rows, 54);
  ASSERT_TRUE(ds->has_gt_poses());
  EXPECT_TRUE(ds->gt_world_from_rig(0).isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  ASSERT_TRUE(ds->has_gt_rig_params());
  EXPECT_EQ(ds->gt_rig_model(), "stereo3");
  ASSERT_TRUE(ds->has_gt_cam_from_rig());
  // The GT parameters (CSV, degrees) and cam_from_rig agree through the rig model.
  const auto model = make_rig_model(ds->gt_rig_model(), ds->rig());
  double max_flex = 0;
  for (size_t i = 0; i < ds->size(); ++i) {
    const Eigen::VectorXd theta = ds->gt_rig_params(i);
    max_flex = std::max(max_flex, theta.cwiseAbs().maxCoeff() * 180 / M_PI);
    for (int c = 0; c < 2; ++c)
      EXPECT_TRUE(model->cam_from_rig(c, theta).isApprox(ds->gt_cam_from_rig(i, c), 1e-8));
  }
  EXPECT_GT(max_flex, 0.05);
  EXPECT_LT(max_flex, 1.2);
  ASSERT_TRUE(ds->has_gt_depth());
  const cv::Mat d = ds->gt_inverse_depth(1, 1);
  EXPECT_EQ(d.type(), CV_32FC1);
  EXPECT_EQ(d.cols, 96);
  // Street: depths mostly 2-30 m, sky NaN at the top.
  int near = 0, finite = 0;
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x)
      if (std::isfinite(d.at<float>(y, x))) {
        ++finite;
        const double z = 1.0 / d.at<float>(y, x);
        if (z > 1.0 && z < 30.0) ++near;
      }
  EXPECT_GT(near, finite / 2);
  EXPECT_LT(finite, d.rows * d.cols);
}

TEST(Synth, KittiLikeWritesKittiCalib) {
  const fs::path dir = render("synth_kitti", small("kitti-like", 2, 124, 38));
  ASSERT_TRUE(fs::exists(dir / "calib.txt"));
  auto as_kitti = open_dataset(dir, DatasetFormat::kKitti);
  ASSERT_EQ(as_kitti->size(), 2u);
  EXPECT_NEAR(as_kitti->rig().cameras[1].rig_from_cam.translation().x(), 0.54, 1e-6);
  EXPECT_NEAR(as_kitti->rig().cameras[0].fx, 62.0 / std::tan(81.64 / 2 * M_PI / 180), 1e-6);
  ASSERT_TRUE(as_kitti->has_gt_poses());
  EXPECT_EQ(as_kitti->frame(1).images[0].cols, 124);
}

TEST(Synth, DeterministicBySeed) {
  const fs::path a = render("synth_det_a", small("ladybug6", 2, 48, 64, 7));
  const fs::path b = render("synth_det_b", small("ladybug6", 2, 48, 64, 7));
  const fs::path c = render("synth_det_c", small("ladybug6", 2, 48, 64, 8));
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    EXPECT_EQ(slurp(e.path()), slurp(b / rel)) << rel;
    ++files;
  }
  EXPECT_GE(files, 6 * 2 * 2 + 6);
  EXPECT_NE(slurp(a / "image_0/000001.png"), slurp(c / "image_0/000001.png"));
  EXPECT_NE(slurp(a / "image_5/000000.png"), slurp(c / "image_5/000000.png"));
}

TEST(Synth, NoiseExposureVignetteChangeImages) {
  synth::SynthOptions o = small("mono", 1, 64, 48);
  const fs::path clean = render("synth_clean", o);
  o.noise_sigma = 3;
  o.exposure = 0.2;
  o.vignette = 0.3;
  const fs::path noisy = render("synth_noisy", o);
  const cv::Mat a = open_dataset(clean)->frame(0).images[0],
                b = open_dataset(noisy)->frame(0).images[0];
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_GT(cv::mean(diff)[0], 1.0);
}

// The consistency criterion: median |I_src - I_dst(warp)| < 2 on co-visible pixels.
TEST(SynthGroundTruth, Paper720pStereoAndTemporal) {
  const fs::path dir = render("synth_gt_paper", small("paper-720p", 3, 320, 180));
  auto ds = open_dataset(dir);
  const WarpStats stereo = warp_error(*ds, 1, 0, 1, 1);
  const WarpStats temporal = warp_error(*ds, 1, 0, 2, 0);
  const WarpStats cross = warp_error(*ds, 0, 1, 2, 0);
  test::diag() << "[paper-720p 320x180] cam0->cam1: median " << stereo.median_abs_error << " on "
               << stereo.pixels << " px; t->t+1: " << temporal.median_abs_error << " on "
               << temporal.pixels << " px; cam1(t)->cam0(t+2): " << cross.median_abs_error << "\n";
  EXPECT_GT(stereo.pixels, 320 * 180 / 3);
  EXPECT_LT(stereo.median_abs_error, 2.0);
  EXPECT_GT(temporal.pixels, 320 * 180 / 3);
  EXPECT_LT(temporal.median_abs_error, 2.0);
  EXPECT_LT(cross.median_abs_error, 2.0);
}

TEST(SynthGroundTruth, Ladybug6NeighboursAndTemporal) {
  const fs::path dir = render("synth_gt_ladybug", small("ladybug6", 2, 192, 256));
  auto ds = open_dataset(dir);
  const WarpStats stereo = warp_error(*ds, 0, 0, 0, 1);
  const WarpStats temporal = warp_error(*ds, 0, 0, 1, 0);
  const WarpStats up = warp_error(*ds, 0, 5, 1, 5);
  test::diag() << "[ladybug6 192x256] cam0->cam1: median " << stereo.median_abs_error << " on "
               << stereo.pixels << " px; t->t+1: " << temporal.median_abs_error << " on "
               << temporal.pixels << " px; up camera t->t+1: " << up.median_abs_error << "\n";
  EXPECT_GT(stereo.pixels, 500);  // slight overlap only
  EXPECT_LT(stereo.median_abs_error, 2.0);
  EXPECT_GT(temporal.pixels, 192 * 256 / 2);
  EXPECT_LT(temporal.median_abs_error, 2.0);
  EXPECT_LT(up.median_abs_error, 2.0);
}

TEST(SynthGroundTruth, AsymmetricFlexIsFreeRotation) {
  synth::SynthOptions o = small("ladybug6", 2, 96, 128);
  o.flex_deg = 0.5;
  const fs::path dir = render("synth_gt_asym", o);
  auto ds = open_dataset(dir);
  EXPECT_EQ(ds->gt_rig_model(), "free_rotation");
  EXPECT_EQ(ds->gt_rig_params(0).size(), 15);
  const WarpStats stereo = warp_error(*ds, 1, 0, 1, 1);
  EXPECT_LT(stereo.median_abs_error, 2.0);
}

// By hand on a full-size render: FLEXVO_SYNTH_CHECK_DIR=<dir> flexvo_test_vo
// --gtest_also_run_disabled_tests --gtest_filter='*FullSizeCheck*' (--flexvo_diagnostics prints
// the figures).
TEST(SynthGroundTruth, DISABLED_FullSizeCheck) {
  const char* env = std::getenv("FLEXVO_SYNTH_CHECK_DIR");
  if (!env) GTEST_SKIP() << "set FLEXVO_SYNTH_CHECK_DIR";
  auto ds = open_dataset(env);
  const int n = ds->rig().num_cameras();
  for (size_t i : {size_t(0), ds->size() / 2, ds->size() - 2}) {
    const WarpStats stereo = warp_error(*ds, i, 0, i, 1 % n);
    const WarpStats temporal = warp_error(*ds, i, 0, i + 1, 0);
    test::diag() << env << " frame " << i << ": cam0->cam1 median " << stereo.median_abs_error
                 << " on " << stereo.pixels << " px; t->t+1 median " << temporal.median_abs_error
                 << " on " << temporal.pixels << " px\n";
    EXPECT_LT(stereo.median_abs_error, 2.0);
    EXPECT_LT(temporal.median_abs_error, 2.0);
  }
}

TEST(SynthBadInput, InterruptedRenderIsNotADataset) {
  const fs::path dir = render("synth_interrupted", small("mono", 1, 32, 24));
  fs::remove(dir / "dataset.yaml");
  EXPECT_TRUE(test::error_contains([&] { open_dataset(dir); }, {"dataset.yaml is missing"}));
}

TEST(SynthBadInput, MismatchedCameraCount) {
  const fs::path dir = render("synth_mismatch", small("mono", 1, 32, 24));
  std::string yaml = slurp(dir / "dataset.yaml");
  yaml.replace(yaml.find("cameras: 1"), 10, "cameras: 2");
  std::ofstream(dir / "dataset.yaml") << yaml;
  EXPECT_TRUE(
      test::error_contains([&] { open_dataset(dir); }, {"mismatched camera counts", "rig.yaml"}));
}

}  // namespace
}  // namespace flexvo
