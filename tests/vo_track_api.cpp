// Tracker API and building blocks: option validation, bad input with field-naming errors,
// adaptive point selection in weak texture, inverse depth pooling, one submission per LM
// evaluation and bit-identical repeats (deterministic reductions).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>

#include "rigs/rig_model.h"
#include "rigs/se3.h"
#include "runtime/error.h"
#include "support/test_support.h"
#include "vo/frame.h"
#include "vo/point_select.h"
#include "vo/tracker.h"

namespace flexvo {
namespace {

Rig small_stereo(int w, int h) { return test::parallel_stereo_rig(w, h, 0.8 * w, 0.3); }

cv::Mat blurred_noise(int w, int h, uint64_t seed, double lo = 0, double hi = 255) {
  cv::Mat f(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.5);
  cv::normalize(f, f, lo, hi, cv::NORM_MINMAX);
  return f;
}

TEST(TrackOptions, DefaultsValidAndBadFieldsNamed) {
  EXPECT_EQ(test::error_of([] { TrackerOptions{}.validate("tracker."); }), "(no error)");
  TrackerOptions o;
  o.finest_level = 7;
  EXPECT_NE(test::error_of([&] { o.validate("tracker."); }).find("finest_level"),
            std::string::npos);
  o = {};
  o.workgroup_size = 96;
  EXPECT_NE(test::error_of([&] { o.validate("tracker."); }).find("workgroup_size"),
            std::string::npos);
  o = {};
  o.points_per_invocation = -1;
  EXPECT_EQ(test::error_of([&] { o.validate("tracker."); }),
            "tracker.points_per_invocation: must be >= 1, or 0 for the device's choice, got -1");
  // 0: the device's choice, 16 on a CPU device (lavapipe), 4 on a GPU; a value >= 1 is kept.
  EXPECT_EQ(points_per_invocation_for(0, "cpu"), 16);
  EXPECT_EQ(points_per_invocation_for(0, "discrete"), 4);
  EXPECT_EQ(points_per_invocation_for(0, "integrated"), 4);
  EXPECT_EQ(points_per_invocation_for(7, "cpu"), 7);
  o = {};
  o.noise_sigma = 0;
  EXPECT_NE(test::error_of([&] { o.validate("tracker."); }).find("noise_sigma"), std::string::npos);
  o = {};
  o.points.block_size = 1;
  EXPECT_NE(test::error_of([&] { o.validate("tracker."); }).find("points.block_size"),
            std::string::npos);
  o = {};
  o.speculate_max_points = -1;
  EXPECT_EQ(test::error_of([&] { o.validate("tracker."); }),
            "tracker.speculate_max_points: must be >= 0");
  o = {};
  o.weak_valid_share = 0.9;
  EXPECT_NE(test::error_of([&] { o.validate("tracker."); }).find("valid_share"), std::string::npos);
}

TEST(TrackPointSelect, AdaptiveThresholdKeepsWeakTexture) {
  const int w = 128, h = 64;
  // Left half strong texture (0..255), right half weak texture (100..112).
  cv::Mat img(h, w, CV_32F);
  blurred_noise(w / 2, h, 1).copyTo(img(cv::Rect(0, 0, w / 2, h)));
  blurred_noise(w / 2, h, 2, 100, 112).copyTo(img(cv::Rect(w / 2, 0, w / 2, h)));
  std::vector<float> grad(2 * size_t(w) * h, 0.0f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, w - 1);
      const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, h - 1);
      grad[2 * (y * w + x)] = (img.at<float>(y, x1) - img.at<float>(y, x0)) / (x1 - x0);
      grad[2 * (y * w + x) + 1] = (img.at<float>(y1, x) - img.at<float>(y0, x)) / (y1 - y0);
    }
  cv::Mat depth(h, w, CV_32F, cv::Scalar(0.5f));
  PointSelectOptions opt;
  opt.min_gradient = 1.0;
  const auto pts = select_points(img.ptr<float>(), grad.data(), w, h, depth, opt);
  int left = 0, right = 0;
  for (const auto& p : pts) {
    (p.x < w / 2 ? left : right)++;
    EXPECT_GE(p.x, 1);
    EXPECT_LE(p.x, w - 2);
    EXPECT_GE(p.y, 1);
    EXPECT_LE(p.y, h - 2);
    EXPECT_FLOAT_EQ(p.intensity, img.at<float>(int(p.y), int(p.x)));
  }
  test::diagf("[ points ] strong half %d, weak half %d of %d pixels each\n", left, right,
              w * h / 2);
  // The weak half's gradients (~2) are far below the strong half's median + offset, so a global
  // threshold would leave it empty; the per-block threshold still gives every weak block its
  // strongest pixels (4 x 4 blocks of 16 px in the weak half).
  EXPECT_GT(left, w * h / 40);
  EXPECT_GE(right, 16);
  EXPECT_LT(left + right, w * h / 2);  // semi-dense, not dense
  // No depth, no point.
  cv::Mat none(h, w, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_TRUE(select_points(img.ptr<float>(), grad.data(), w, h, none, opt).empty());
}

TEST(TrackPointSelect, PoolInverseDepthMeansAndRejectsEdges) {
  cv::Mat d(4, 6, CV_32F, cv::Scalar(0.5f));
  d.at<float>(0, 0) = 0.4f;           // block (0,0): mean of 0.4, 0.5, 0.5, 0.5 but spread 0.1/0.5
  d.at<float>(0, 2) = NAN;            // block (1,0): 3 valid, mean 0.5
  d.at<float>(2, 4) = 2.0f;           // block (2,1): depth edge
  const cv::Mat p = pool_inverse_depth(d, 0.25);
  ASSERT_EQ(p.cols, 3);
  ASSERT_EQ(p.rows, 2);
  EXPECT_NEAR(p.at<float>(0, 0), 0.475f, 1e-6);
  EXPECT_NEAR(p.at<float>(0, 1), 0.5f, 1e-6);
  EXPECT_TRUE(std::isnan(p.at<float>(1, 2)));
  // With variances: the mean of the valid children's, NaN where the depth is.
  cv::Mat v(4, 6, CV_32F, cv::Scalar(0.01f));
  v.at<float>(0, 1) = 0.05f;  // block (0,0): (0.01 + 0.05 + 0.01 + 0.01) / 4
  v.at<float>(0, 2) = 7.0f;   // under the NaN depth: not counted
  cv::Mat pd, pv;
  pool_inverse_depth(d, v, 0.25, &pd, &pv);
  EXPECT_EQ(pd.at<float>(0, 0), p.at<float>(0, 0));
  EXPECT_EQ(pd.at<float>(0, 1), p.at<float>(0, 1));
  EXPECT_NEAR(pv.at<float>(0, 0), 0.02f, 1e-7);
  EXPECT_NEAR(pv.at<float>(0, 1), 0.01f, 1e-7);
  EXPECT_TRUE(std::isnan(pv.at<float>(1, 2)));
  EXPECT_TRUE(std::isnan(pd.at<float>(1, 2)));
}

TEST(TrackerApi, BadInputNamesTheProblem) {
  auto& ctx = test::context();
  const Rig rig = small_stereo(96, 72);
  auto model = make_rig_model("stereo3", rig);
  TrackerOptions o;
  o.tracking_pairs = "0-2";
  EXPECT_NE(test::error_of([&] { Tracker t(ctx, rig, *model, o); }).find("tracking_pairs"),
            std::string::npos);
  o = {};
  o.max_iterations = 0;
  EXPECT_NE(test::error_of([&] { Tracker t(ctx, rig, *model, o); }).find("max_iterations"),
            std::string::npos);
  Tracker tracker(ctx, rig, *model, {});
  vk::ImageOps ops(ctx);
  GpuFrame kf(ctx, ops, rig, 3);
  EXPECT_NE(test::error_of([&] {
              tracker.track(kf, Eigen::Isometry3d::Identity(), model->rest_params());
            }).find("no keyframe"),
            std::string::npos);
  const cv::Mat depth(72, 96, CV_32F, cv::Scalar(0.5f));
  EXPECT_NE(test::error_of([&] {
              tracker.set_keyframe(kf, {depth}, model->rest_params());
            }).find("1 map(s) for a rig of 2"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] {
              tracker.set_keyframe(kf, {depth, cv::Mat(10, 10, CV_32F)}, model->rest_params());
            }).find("camera 1"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] {
              tracker.set_keyframe(kf, {depth, depth}, Eigen::VectorXd(2));
            }).find("theta"),
            std::string::npos);
  EXPECT_EQ(ctx.validation_message_count(), 0u);
}

// A 160x120 stereo keyframe of two blurred-noise images (seeds seed and seed + 1) at a
// constant inverse depth of 0.4, pyramids built.
struct NoiseKeyframe {
  static constexpr int w = 160, h = 120;
  Rig rig = small_stereo(w, h);
  std::unique_ptr<RigModel> model = make_rig_model("stereo3", rig);
  vk::ImageOps ops;
  GpuFrame kf;
  cv::Mat depth = cv::Mat(h, w, CV_32F, cv::Scalar(0.4f));
  NoiseKeyframe(vk::Context& ctx, int seed) : ops(ctx), kf(ctx, ops, rig, 4) {
    vk::Stream stream(ctx);
    std::vector<cv::Mat> ims;
    for (int c = 0; c < 2; ++c) {
      cv::Mat u8;
      blurred_noise(w, h, seed + c).convertTo(u8, CV_8U);
      ims.push_back(u8);
    }
    kf.upload_and_record(stream, ims);
    stream.submit_and_wait();
  }
};

TEST(TrackerApi, OneSubmissionPerEvaluationAndDeterministic) {
  auto& ctx = test::context();
  const NoiseKeyframe k(ctx, 5);
  TrackerOptions opt;
  opt.levels = 3;
  opt.tracking_pairs = "intra";  // the two noise images are not views of one scene
  opt.apply_post_step = false;
  opt.speculate_max_points = 0;  // one state per evaluation (speculation: the next test)
  Tracker tracker(ctx, k.rig, *k.model, opt);
  tracker.set_keyframe(k.kf, {k.depth, k.depth}, k.model->rest_params());
  Vec6 xi;
  xi << 0.01, 0.005, -0.01, 0.004, -0.003, 0.002;
  const TrackResult a = tracker.track(k.kf, se3_exp(xi), k.model->rest_params());
  tracker.set_keyframe(k.kf, {k.depth, k.depth}, k.model->rest_params());  // resets brightness
  const TrackResult b = tracker.track(k.kf, se3_exp(xi), k.model->rest_params());
  // Every LM evaluation (all pairs of a level) is one submission; one initial per level.
  EXPECT_EQ(a.submissions, a.iterations + 3);
  EXPECT_EQ(a.iterations_per_level.size(), 3u);
  // Tracking the keyframe against itself comes back to identity.
  EXPECT_LT(se3_log(a.rigf_from_rigk).norm(), 1e-4);
  EXPECT_LT(a.theta_optimized.norm(), 1e-4);
  EXPECT_EQ(a.status, TrackStatus::kOk);
  EXPECT_GT(a.valid_share, 0.9);
  EXPECT_LT(a.residual_rms, 0.5);
  // Deterministic reductions: bit-identical repeats.
  EXPECT_EQ(a.rigf_from_rigk.matrix(), b.rigf_from_rigk.matrix());
  EXPECT_EQ(a.theta_optimized, b.theta_optimized);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(ctx.validation_message_count(), 0u);
}

// tracker.speculate_max_points: the step of the next lambda evaluated in the same submission.
// The result is the same bit for bit as without it, with fewer submissions where steps were
// rejected.
TEST(TrackerApi, SpeculativeStepsGiveTheSameResultInFewerSubmissions) {
  auto& ctx = test::context();
  const NoiseKeyframe k(ctx, 7);
  auto run = [&](int speculate_max_points, const Vec6& xi) {
    TrackerOptions opt;
    opt.levels = 4;
    opt.tracking_pairs = "intra";
    opt.apply_post_step = false;
    opt.speculate_max_points = speculate_max_points;
    Tracker tracker(ctx, k.rig, *k.model, opt);
    tracker.set_keyframe(k.kf, {k.depth, k.depth}, k.model->rest_params());
    return tracker.track(k.kf, se3_exp(xi), k.model->rest_params());
  };
  int saved = 0;
  for (double s : {1.0, 3.0, 6.0}) {
    Vec6 xi;
    xi << 0.01 * s, 0.005 * s, -0.01 * s, 0.004 * s, -0.003 * s, 0.002 * s;
    const TrackResult off = run(0, xi), on = run(1 << 30, xi);  // on: every level
    EXPECT_EQ(on.rigf_from_rigk.matrix(), off.rigf_from_rigk.matrix()) << s;
    EXPECT_EQ(on.theta_optimized, off.theta_optimized) << s;
    EXPECT_EQ(on.brightness, off.brightness) << s;
    EXPECT_EQ(on.residual_rms, off.residual_rms) << s;
    EXPECT_EQ(on.iterations_per_level, off.iterations_per_level) << s;
    EXPECT_LE(on.submissions, off.submissions) << s;
    EXPECT_GT(on.points_evaluated, off.points_evaluated) << s;
    test::diagf("start x%.0f: %d iterations, submissions %d -> %d\n", s, off.iterations,
                off.submissions, on.submissions);
    saved += off.submissions - on.submissions;
  }
  EXPECT_GT(saved, 0);  // some step was rejected and its successor came with it
  EXPECT_EQ(ctx.validation_message_count(), 0u);
}

// end_level stops the descent after that level: the result is the full descent's state after
// that level (continued from it at the next level, the descent ends where the full one does,
// bit for bit), with that level's residual. The pan settling scores its coarse grid so.
TEST(TrackerApi, EndLevelStopsTheDescentWhereTheFullOnePasses) {
  auto& ctx = test::context();
  NoiseKeyframe k(ctx, 9);
  // The frame: the keyframe's images moved by a fraction of a pixel, so that every level moves
  // the pose.
  GpuFrame frame(ctx, k.ops, k.rig, 4);
  {
    std::vector<cv::Mat> ims;
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 0.6, 0, 1, -0.4);
    for (int c = 0; c < 2; ++c) {
      cv::Mat moved, u8;
      cv::warpAffine(blurred_noise(k.w, k.h, 9 + c), moved, shift, cv::Size(k.w, k.h),
                     cv::INTER_LINEAR, cv::BORDER_REFLECT);
      moved.convertTo(u8, CV_8U);
      ims.push_back(u8);
    }
    vk::Stream stream(ctx);
    frame.upload_and_record(stream, ims);
    stream.submit_and_wait();
  }
  TrackerOptions opt;
  opt.levels = 4;
  opt.tracking_pairs = "intra";
  opt.apply_post_step = false;
  Tracker tracker(ctx, k.rig, *k.model, opt);
  Vec6 xi;
  xi << 0.02, 0.01, -0.02, 0.008, -0.006, 0.004;
  const Eigen::VectorXd rest = k.model->rest_params();
  tracker.set_keyframe(k.kf, {k.depth, k.depth}, rest);
  const TrackResult full = tracker.track(frame, se3_exp(xi), rest);
  tracker.set_keyframe(k.kf, {k.depth, k.depth}, rest);  // resets brightness
  const TrackResult part = tracker.track(frame, se3_exp(xi), rest, nullptr, -1, 2);
  ASSERT_EQ(full.iterations_per_level.size(), 4u);
  ASSERT_EQ(part.iterations_per_level.size(), 2u);  // levels 3, 2
  for (int l = 2; l < 4; ++l)
    EXPECT_EQ(part.iterations_per_level[l - 2], full.iterations_per_level[l]) << "level " << l;
  EXPECT_NE(part.rigf_from_rigk.matrix(), full.rigf_from_rigk.matrix());  // levels 1, 0 moved it
  // Levels 1 and 0 from the partial result (its brightness stays in the tracker): the full one.
  const TrackResult rest_of =
      tracker.track(frame, part.rigf_from_rigk, part.theta_optimized, nullptr, 1);
  EXPECT_EQ(rest_of.rigf_from_rigk.matrix(), full.rigf_from_rigk.matrix());
  EXPECT_EQ(rest_of.theta_optimized, full.theta_optimized);
  EXPECT_EQ(rest_of.residual_rms, full.residual_rms);
  ASSERT_EQ(rest_of.iterations_per_level.size(), 2u);
  EXPECT_EQ(rest_of.iterations_per_level[0], full.iterations_per_level[0]);
  EXPECT_EQ(rest_of.iterations_per_level[1], full.iterations_per_level[1]);
  // An end level below finest_level is finest_level; above the start level, the start level.
  opt.finest_level = 2;
  Tracker coarse(ctx, k.rig, *k.model, opt);
  coarse.set_keyframe(k.kf, {k.depth, k.depth}, rest);
  EXPECT_EQ(coarse.track(frame, se3_exp(xi), rest, nullptr, -1, 0).iterations_per_level.size(), 2u);
  coarse.set_keyframe(k.kf, {k.depth, k.depth}, rest);
  EXPECT_EQ(coarse.track(frame, se3_exp(xi), rest, nullptr, 2, 3).iterations_per_level.size(), 1u);
  EXPECT_EQ(ctx.validation_message_count(), 0u);
}

}  // namespace
}  // namespace flexvo
