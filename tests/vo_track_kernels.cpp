// Tracking kernels against the double-precision CPU reference (per-point residuals and
// Jacobians, reduced H and g), and every Jacobian of the full LM system (pose, rig parameters,
// brightness) against central differences of the reference energy.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>

#include "reference/track_reference.h"
#include "rigs/se3.h"
#include "support/test_support.h"
#include "vo/frame.h"
#include "vo/keyframe_points.h"
#include "vo/tracker_kernels.h"
#include "vo/tracker_system.h"

namespace flexvo {
namespace {

Rig test_rig(int cams, int width, int height) {
  Rig rig;
  for (int c = 0; c < cams; ++c) {
    CameraCalibration cam;
    cam.name = "cam" + std::to_string(c);
    cam.width = width;
    cam.height = height;
    cam.fx = 0.8 * width;
    cam.fy = 0.8 * width + 1.5;
    cam.cx = 0.5 * width + 0.3;
    cam.cy = 0.5 * height - 0.7;
    cam.rig_from_cam.setIdentity();
    if (c > 0) {
      cam.rig_from_cam.linear() = so3_exp(Eigen::Vector3d(0.01 * c, -0.02 * c, 0.005));
      cam.rig_from_cam.translation() = Eigen::Vector3d(0.2 * c, 0.01 * c, -0.005 * c);
    }
    rig.cameras.push_back(cam);
  }
  return rig;
}

cv::Mat noise_image(int width, int height, uint64_t seed) {
  cv::Mat f(height, width, CV_32F);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.6);
  cv::normalize(f, f, 0, 255, cv::NORM_MINMAX);
  cv::Mat u8;
  f.convertTo(u8, CV_8U);
  return u8;
}

cv::Mat depth_field(int width, int height, int cam) {
  cv::Mat d(height, width, CV_32F);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const bool hole = x > width / 3 && x < width / 2 && y > height / 4 && y < height / 2;
      d.at<float>(y, x) = hole ? std::numeric_limits<float>::quiet_NaN()
                               : float(0.25 + 0.4 * x / width + 0.1 * std::sin(0.05 * y + cam));
    }
  return d;
}

reference::TrackCamera ref_camera(const PinholeLevel& k) { return {k.fx, k.fy, k.cx, k.cy}; }

struct ParityCase {
  bool brightness;
  int level;
  const char* reduction;
  bool depth_variance = false;  // weight residuals by a per-point depth variance
  // Points per invocation; 0 is the device's choice (16 on lavapipe), which with 64
  // invocations puts several workgroups and a partial last one on level 0.
  int points_per_invocation = 3;
  // Every pair's points in one workgroup (checked): the partials are the sums, and the second
  // pass of the reduction is left out (TrackKernels::evaluate).
  bool one_group = false;
};

// A variance field that spans certain to very uncertain points (sigma 0 to 40% of the depth).
cv::Mat variance_field(const cv::Mat& depth) {
  cv::Mat v(depth.size(), CV_32F);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const double s = 0.4 * depth.at<float>(y, x) * x / depth.cols;
      v.at<float>(y, x) = float(s * s);
    }
  return v;
}

class TrackKernelParity : public ::testing::TestWithParam<ParityCase> {};

TEST_P(TrackKernelParity, MatchesReference) {
  const ParityCase pc = GetParam();
  auto& ctx = test::context();
  const int W = 173, Hh = 131;  // not multiples of any workgroup size
  const Rig rig = test_rig(2, W, Hh);
  vk::ImageOps ops(ctx);
  vk::Stream stream(ctx);
  GpuFrame keyframe(ctx, ops, rig, 3), frame(ctx, ops, rig, 3);
  keyframe.upload_and_record(stream, {noise_image(W, Hh, 1), noise_image(W, Hh, 2)});
  frame.upload_and_record(stream, {noise_image(W, Hh, 3), noise_image(W, Hh, 4)});
  stream.submit_and_wait();
  const std::vector<cv::Mat> depth = {depth_field(W, Hh, 0), depth_field(W, Hh, 1)};
  std::vector<cv::Mat> var;
  if (pc.depth_variance) var = {variance_field(depth[0]), variance_field(depth[1])};
  const KeyframePoints points(ctx, keyframe, depth, {}, var);
  const double noise_var = pc.depth_variance ? 16.0 : 0.0;

  // All four pairs with distinct poses and brightness.
  std::vector<PairState> pairs;
  for (int ci = 0; ci < 2; ++ci)
    for (int cj = 0; cj < 2; ++cj) {
      PairState s;
      s.key_cam = ci;
      s.frame_cam = cj;
      Vec6 xi;
      xi << 0.02 * (ci - cj) + 0.01, -0.01, 0.03 * cj, 0.01 * ci, -0.015, 0.02 * cj - 0.01;
      s.camj_from_cami = se3_exp(xi);
      s.gain = pc.brightness ? 1.0 + 0.05 * (ci + 2 * cj) : 1.0;
      s.bias = pc.brightness ? -4.0 + 3.0 * cj : 0.0;
      pairs.push_back(s);
    }
  const double huber = 6.0;
  if (std::string(pc.reduction) == "subgroup" && !ctx.info().subgroup_arithmetic)
    GTEST_SKIP() << "no subgroup arithmetic on " << ctx.info().name;
  TrackKernels kernels(ctx, 64, pc.points_per_invocation, pc.reduction);
  kernels.record_frame(stream, frame);
  std::vector<float> debug;
  // Per pair: the same-camera pairs unweighted, as the tracker's default "cross" has them.
  for (auto& pr : pairs) pr.noise_var = pr.key_cam != pr.frame_cam ? noise_var : 0.0;
  const auto sums = kernels.evaluate(stream, points, frame, pc.level, pairs, pc.brightness, huber,
                                     &debug);

  std::vector<HostPyramid> host;
  for (int c = 0; c < 2; ++c) host.push_back(download_pyramid(frame.pyramid(c)));
  size_t debug_index = 0;
  double worst_h = 0, worst_g = 0, worst_r = 0, worst_j = 0;
  int down_weighted = 0, near_certain = 0, total_valid = 0;  // reference f < 0.5, f > 0.95
  for (size_t p = 0; p < pairs.size(); ++p) {
    const auto& pr = pairs[p];
    const auto& hp = host[pr.frame_cam];
    const auto& sz = hp.sizes[pc.level];
    const auto image = reference::bilinear_image(
        hp.intensity.data() + hp.offsets[pc.level],
        hp.gradient.data() + 2 * size_t(hp.offsets[pc.level]), sz.width, sz.height);
    const auto cam = ref_camera(frame.intrinsics(pr.frame_cam)[pc.level]);
    std::vector<reference::TrackPoint> ref_points;
    const uint32_t off = points.offset(pr.key_cam, pc.level);
    for (uint32_t i = 0; i < points.count(pr.key_cam, pc.level); ++i) {
      const auto& q = points.packed()[off + i];
      ref_points.push_back({q[0], q[1], q[2], q[3], points.pixels()[off + i].inv_depth_var});
    }
    ASSERT_GT(ref_points.size(), 300u);
    if (pc.one_group) {
      ASSERT_LE(ref_points.size(), size_t(64 * pc.points_per_invocation));
    }
    // Per point. A float warp places the sample ~1e-5 px off (u ~ 100, float epsilon), which
    // moves r by |grad| * 1e-5: so r is compared in intensity units and J against the pair's
    // largest |J| entry; the 1e-4 relative bound applies to the reduced sums below.
    std::vector<reference::TrackResidual> ref_res;
    double jmax = 0;
    for (const auto& rp : ref_points) {
      ref_res.push_back(reference::track_residual(rp, pr.camj_from_cami, cam, image, pr.gain,
                                                  pr.bias, huber, pr.noise_var));
      if (ref_res.back().valid) jmax = std::max(jmax, ref_res.back().J.cwiseAbs().maxCoeff());
    }
    int valid = 0;
    for (const auto& res : ref_res) {
      const float* d = &debug[debug_index++ * kTrackDebugWidth];
      ASSERT_EQ(res.valid, d[2] != 0.0f);
      if (!res.valid) continue;
      ++valid;
      ++total_valid;
      down_weighted += res.f < 0.5;
      near_certain += res.f > 0.95;
      worst_r = std::max(worst_r, std::abs(d[0] - res.r));
      EXPECT_NEAR(d[3], res.u, 1e-3);
      EXPECT_NEAR(d[4], res.v, 1e-3);
      EXPECT_NEAR(d[1], res.w, 1e-4);
      for (int k = 0; k < 6; ++k) worst_j = std::max(worst_j, std::abs(d[6 + k] - res.J(k)) / jmax);
    }
    EXPECT_GT(valid, 100) << "pair " << p;
    // Reduced sums.
    const auto ref = reference::track_pair_sums(ref_points, pr.camj_from_cami, cam, image, pr.gain,
                                                pr.bias, huber, pc.brightness, pr.noise_var);
    const PairSystem a = unpack_pair_sums(sums[p], pc.brightness);
    const PairSystem b = unpack_pair_sums(ref, pc.brightness);
    EXPECT_EQ(a.count, b.count);
    EXPECT_NEAR(a.energy, b.energy, 1e-4 * b.energy);
    Eigen::MatrixXd Ha = Eigen::MatrixXd::Zero(8, 8), Hb = Ha;
    Eigen::VectorXd ga = Eigen::VectorXd::Zero(8), gb = ga;
    const Mat6X I6 = Mat6::Identity();
    add_pair_system(a, I6, pc.brightness ? 6 : -1, Ha, ga);
    add_pair_system(b, I6, pc.brightness ? 6 : -1, Hb, gb);
    // Normalised per block (the brightness columns scale with I_i, the pose ones with f).
    const double eh = (Ha - Hb).cwiseAbs().maxCoeff() / Hb.cwiseAbs().maxCoeff();
    const double eg = (ga - gb).norm() / gb.norm();
    worst_h = std::max(worst_h, eh);
    worst_g = std::max(worst_g, eg);
    EXPECT_LE(eh, 1e-4) << "pair " << p;
    EXPECT_LE(eg, 1e-4) << "pair " << p;
    // Also per element of the pose block against its own diagonal scale.
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        EXPECT_LE(std::abs(Ha(i, j) - Hb(i, j)), 1e-4 * std::sqrt(Hb(i, i) * Hb(j, j)));
  }
  EXPECT_LE(worst_r, 2e-3);  // intensity units (of 255)
  EXPECT_LE(worst_j, 1e-4);
  if (pc.depth_variance) {  // the weighting acted, both ways, on at least 5% of the points
    EXPECT_GT(down_weighted, total_valid / 20);
    EXPECT_GT(near_certain, total_valid / 20);
  } else {
    EXPECT_EQ(down_weighted, 0);
  }
  test::diagf(
      "[ parity ] %s level %d brightness %d, %d points per invocation: max rel err H %.2e "
      "g %.2e; per point |dr| %.2e, |dJ|/max|J| %.2e; depth-variance weight < 0.5 / > 0.95: "
      "%d / %d of %d\n",
      pc.reduction, pc.level, pc.brightness ? 1 : 0,
      points_per_invocation_for(pc.points_per_invocation, ctx.info().type), worst_h, worst_g,
      worst_r, worst_j, down_weighted, near_certain, total_valid);
  EXPECT_EQ(ctx.validation_message_count(), 0u);
}

INSTANTIATE_TEST_SUITE_P(Levels, TrackKernelParity,
                         ::testing::Values(ParityCase{false, 0, "shared"},
                                           ParityCase{true, 0, "shared"},
                                           ParityCase{true, 1, "shared"},
                                           ParityCase{false, 2, "shared"},
                                           ParityCase{false, 0, "subgroup"},
                                           ParityCase{true, 1, "subgroup"},
                                           ParityCase{true, 0, "shared", true},
                                           ParityCase{false, 1, "shared", true},
                                           ParityCase{true, 0, "subgroup", false, 16},
                                           ParityCase{false, 0, "shared", true, 0},
                                           ParityCase{true, 2, "shared", false, 32, true},
                                           ParityCase{false, 2, "subgroup", false, 32, true}));

// A frame uploaded for some cameras only (what the odometry does between keyframes): the
// others hold no image of it and say so, tracking reads the uploaded ones exactly as from a
// frame uploaded whole, and upload_rest completes it to the same pyramids.
// The pan settling selects one keyframe's points from a dozen depths; KeyframeImageCache keeps
// the images' part of the selection between the calls. The points must be those of a selection
// without it, for another depth, and for a new upload into the same GpuFrame (whose serial tells
// the cache that its copy is stale).
TEST(KeyframePoints, ImageCacheGivesTheSamePoints) {
  auto& ctx = test::context();
  const int W = 173, Hh = 131;
  const Rig rig = test_rig(2, W, Hh);
  vk::ImageOps ops(ctx);
  vk::Stream stream(ctx);
  GpuFrame keyframe(ctx, ops, rig, 3);
  keyframe.upload_and_record(stream, {noise_image(W, Hh, 1), noise_image(W, Hh, 2)});
  stream.submit_and_wait();
  const uint64_t first_serial = keyframe.upload_serial(0);
  EXPECT_NE(first_serial, 0u);
  EXPECT_NE(keyframe.upload_serial(1), first_serial);
  std::vector<cv::Mat> depth = {depth_field(W, Hh, 0), depth_field(W, Hh, 1)};
  std::vector<cv::Mat> other = {depth[0].clone(), depth[1].clone()};
  for (int c = 0; c < 2; ++c)  // another depth: a band without estimates, the rest scaled
    for (int y = 0; y < Hh; ++y)
      for (int x = 0; x < W; ++x)
        other[c].at<float>(y, x) = x > 40 && x < 90 ? NAN : 1.3f * depth[c].at<float>(y, x);
  auto expect_same = [](const KeyframePoints& a, const KeyframePoints& b, const char* what) {
    ASSERT_EQ(a.pixels().size(), b.pixels().size()) << what;
    EXPECT_GT(a.pixels().size(), 1000u) << what;
    size_t diff = 0;
    for (size_t i = 0; i < a.pixels().size(); ++i) {
      const auto &p = a.pixels()[i], &q = b.pixels()[i];
      diff += p.x != q.x || p.y != q.y || p.inv_depth != q.inv_depth || p.intensity != q.intensity;
    }
    EXPECT_EQ(diff, 0u) << what;
    for (int c = 0; c < a.num_cameras(); ++c)
      for (int l = 0; l < a.num_levels(); ++l) EXPECT_EQ(a.count(c, l), b.count(c, l)) << what;
  };
  KeyframeImageCache cache;
  expect_same(KeyframePoints(ctx, keyframe, depth, {}, {}, &cache),
              KeyframePoints(ctx, keyframe, depth, {}, {}), "first call");
  ASSERT_EQ(cache.cameras.size(), 2u);
  EXPECT_EQ(cache.cameras[0].serial, first_serial);
  expect_same(KeyframePoints(ctx, keyframe, other, {}, {}, &cache),
              KeyframePoints(ctx, keyframe, other, {}, {}), "another depth");
  keyframe.upload_and_record(stream, {noise_image(W, Hh, 3), noise_image(W, Hh, 4)});
  stream.submit_and_wait();
  EXPECT_GT(keyframe.upload_serial(0), first_serial);
  const KeyframePoints fresh(ctx, keyframe, depth, {}, {});
  expect_same(KeyframePoints(ctx, keyframe, depth, {}, {}, &cache), fresh, "a new upload");
  EXPECT_EQ(cache.cameras[0].serial, keyframe.upload_serial(0));
  PointSelectOptions coarser;
  coarser.block_size = 32;
  expect_same(KeyframePoints(ctx, keyframe, depth, coarser, {}, &cache),
              KeyframePoints(ctx, keyframe, depth, coarser, {}), "other grid options");
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

TEST(GpuFrame, CamerasLeftOutHoldNoImageUntilUploaded) {
  auto& ctx = test::context();
  const int W = 97, Hh = 61;
  const Rig rig = test_rig(2, W, Hh);
  vk::ImageOps ops(ctx);
  vk::Stream stream(ctx);
  const std::vector<cv::Mat> key_images = {noise_image(W, Hh, 1), noise_image(W, Hh, 2)};
  const std::vector<cv::Mat> images = {noise_image(W, Hh, 3), noise_image(W, Hh, 4)};
  GpuFrame keyframe(ctx, ops, rig, 3), whole(ctx, ops, rig, 3), part(ctx, ops, rig, 3);
  keyframe.upload_and_record(stream, key_images);
  whole.upload_and_record(stream, images);
  // part first holds another frame whole, so that a stale camera would have an image to read.
  part.upload_and_record(stream, key_images);
  stream.submit_and_wait();
  const std::vector<bool> cam0 = {true, false};
  part.upload_and_record(stream, images, &cam0);
  stream.submit_and_wait();
  EXPECT_TRUE(part.uploaded(0));
  EXPECT_FALSE(part.uploaded(1));
  EXPECT_EQ(test::error_of([&] { part.pyramid(1); }),
            "GpuFrame: camera 1 holds no image of this frame");

  const std::vector<cv::Mat> depth = {depth_field(W, Hh, 0), depth_field(W, Hh, 1)};
  const KeyframePoints points(ctx, keyframe, depth, {}, {});
  PairState p00, p01;
  p00.camj_from_cami = se3_exp((Vec6() << 0.01, -0.01, 0.02, 0.01, -0.015, 0.0).finished());
  p01 = p00;
  p01.frame_cam = 1;
  TrackKernels kernels(ctx, 64, 3, "shared");
  kernels.record_frame(stream, whole);
  const auto from_whole = kernels.evaluate(stream, points, whole, 0, {p00}, false, 6.0, nullptr);
  kernels.record_frame(stream, part);
  const auto from_part = kernels.evaluate(stream, points, part, 0, {p00}, false, 6.0, nullptr);
  ASSERT_EQ(from_part.size(), 1u);
  EXPECT_GT(unpack_pair_sums(from_part[0], false).count, 100);
  EXPECT_EQ(from_part[0], from_whole[0]);  // the same sums bit for bit
  EXPECT_EQ(test::error_of(
                [&] { kernels.evaluate(stream, points, part, 0, {p01}, false, 6.0, nullptr); }),
            "TrackKernels::evaluate: camera 1 of the frame was not uploaded");

  EXPECT_EQ(part.upload_rest(stream, images), size_t(W) * Hh);  // camera 1, 8 bits a pixel
  stream.submit_and_wait();
  EXPECT_EQ(part.upload_rest(stream, images), 0u);  // nothing left
  for (int c = 0; c < 2; ++c) {
    const HostPyramid a = download_pyramid(part.pyramid(c)), b = download_pyramid(whole.pyramid(c));
    EXPECT_EQ(a.intensity, b.intensity) << "camera " << c;
    EXPECT_EQ(a.gradient, b.gradient) << "camera " << c;
  }
  EXPECT_EQ(ctx.validation_message_count(), 0u);
}

// Smooth analytic images with exact gradients, so that numeric differences of the energy see
// exactly the gradient the Jacobian uses.
reference::TrackImage analytic_image(int width, int height, int cam) {
  reference::TrackImage im;
  im.width = width;
  im.height = height;
  const double c = 0.7 * cam;
  im.sample = [c](double u, double v, double* I, Eigen::Vector2d* g) {
    const double a = 0.11 * u + 0.07 * v + c, b = 0.05 * u - 0.13 * v + 2 * c;
    *I = 120 + 60 * std::sin(a) + 40 * std::cos(b) + 20 * std::sin(0.3 * u) * std::cos(0.2 * v);
    (*g)(0) = 60 * 0.11 * std::cos(a) - 40 * 0.05 * std::sin(b) +
              20 * 0.3 * std::cos(0.3 * u) * std::cos(0.2 * v);
    (*g)(1) = 60 * 0.07 * std::cos(a) + 40 * 0.13 * std::sin(b) -
              20 * 0.2 * std::sin(0.3 * u) * std::sin(0.2 * v);
  };
  return im;
}

struct JacobianCase {
  const char* model;
  int cameras;
  bool brightness;
};

class TrackJacobian : public ::testing::TestWithParam<JacobianCase> {};

TEST_P(TrackJacobian, FullSystemMatchesCentralDifferences) {
  const JacobianCase jc = GetParam();
  const int W = 120, Hh = 90;
  const Rig rig = test_rig(jc.cameras, W, Hh);
  auto model = make_rig_model(jc.model, rig);
  const int k = model->num_params();
  reference::TrackProblem pb;
  pb.model = model.get();
  pb.pairs = parse_pairs("all", jc.cameras, "pairs").dynamic_pairs;
  pb.brightness = jc.brightness;
  pb.huber = 8.0;
  pb.theta_kf = Eigen::VectorXd::Constant(k, 0.003);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-15, 15);
  for (int c = 0; c < jc.cameras; ++c) {
    const auto kc = pinhole_levels(rig.cameras[c], 1)[0];
    pb.cameras.push_back({kc.fx, kc.fy, kc.cx, kc.cy});
    pb.images.push_back(analytic_image(W, Hh, c));
    std::vector<reference::TrackPoint> pts;
    for (int y = 10; y < Hh - 10; y += 7)
      for (int x = 10; x < W - 10; x += 7) {
        double I;
        Eigen::Vector2d g;
        pb.images[c].sample(x + 0.3, y - 0.2, &I, &g);
        pts.push_back({(x - kc.cx) / kc.fx, (y - kc.cy) / kc.fy,
                       0.3 + 0.3 * x / W + 0.1 * y / Hh, I + noise(rng)});
      }
    pb.points.push_back(pts);
  }
  reference::TrackState st;
  Vec6 xi;
  xi << 0.03, -0.01, 0.05, 0.01, -0.02, 0.005;
  st.rigf_from_rigk = se3_exp(xi);
  st.theta = Eigen::VectorXd::LinSpaced(k, -0.01, 0.012);
  for (size_t p = 0; p < pb.pairs.size(); ++p) st.brightness.emplace_back(1.04 + 0.01 * p, 2.5);

  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  reference::track_system(pb, st, H, g);
  const int n = static_cast<int>(g.size());
  ASSERT_EQ(n, 6 + k + (jc.brightness ? 2 * static_cast<int>(pb.pairs.size()) : 0));

  // Steps of the central differences: 1e-7 for motion and rig parameters, 1e-5 for brightness.
  Eigen::VectorXd steps(n);
  for (int i = 0; i < n; ++i) steps(i) = i >= 6 + k ? 1e-5 : 1e-7;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  // g = dE/dx by central differences of the energy.
  const Eigen::VectorXd g_num =
      test::numeric_jacobian(
          [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
            return Eigen::VectorXd::Constant(
                1, reference::track_energy(pb, reference::track_state_plus(pb, st, d)));
          },
          zero, steps)
          .row(0)
          .transpose();
  // H = J^T W J with J from central differences of every residual.
  std::vector<reference::TrackResidual> base;
  auto residuals = [&](const reference::TrackState& s) {
    std::vector<reference::TrackResidual> out;
    for (size_t p = 0; p < pb.pairs.size(); ++p) {
      const auto& pr = pb.pairs[p];
      const Eigen::Isometry3d T = model->cam_from_rig(pr.frame_cam, s.theta) * s.rigf_from_rigk *
                                  model->cam_from_rig(pr.key_cam, pb.theta_kf).inverse();
      const double a = pb.brightness ? s.brightness[p].x() : 1.0;
      const double b = pb.brightness ? s.brightness[p].y() : 0.0;
      for (const auto& pt : pb.points[pr.key_cam])
        out.push_back(reference::track_residual(pt, T, pb.cameras[pr.frame_cam],
                                                pb.images[pr.frame_cam], a, b, pb.huber));
    }
    return out;
  };
  base = residuals(st);
  Eigen::MatrixXd J = test::numeric_jacobian(
      [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        const auto res = residuals(reference::track_state_plus(pb, st, d));
        Eigen::VectorXd r(res.size());
        for (size_t m = 0; m < res.size(); ++m) r(m) = res[m].r;
        return r;
      },
      zero, steps);
  for (size_t m = 0; m < base.size(); ++m)
    if (!base[m].valid) J.row(m).setZero();
  Eigen::VectorXd w(base.size());
  int valid = 0;
  for (size_t m = 0; m < base.size(); ++m) {
    w(m) = base[m].valid ? base[m].w : 0.0;
    valid += base[m].valid;
  }
  ASSERT_GT(valid, 200);
  const Eigen::MatrixXd H_num = J.transpose() * w.asDiagonal() * J;

  // Scale-aware comparison: each entry against sqrt(H_ii H_jj), each g entry against
  // sqrt(H_ii * E) (the natural size of a gradient in that unknown).
  const double E = reference::track_energy(pb, st);
  double worst_g = 0, worst_h = 0;
  for (int i = 0; i < n; ++i) {
    worst_g = std::max(worst_g, std::abs(g(i) - g_num(i)) / std::sqrt(H(i, i) * E));
    for (int j = 0; j < n; ++j)
      worst_h = std::max(worst_h, std::abs(H(i, j) - H_num(i, j)) / std::sqrt(H(i, i) * H(j, j)));
  }
  test::diagf("[ jacobian ] %s (%d cams, brightness %d): n=%d max rel err g %.2e H %.2e\n",
              jc.model, jc.cameras, jc.brightness ? 1 : 0, n, worst_g, worst_h);
  EXPECT_LE(worst_g, 1e-6);
  EXPECT_LE(worst_h, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Models, TrackJacobian,
                         ::testing::Values(JacobianCase{"rigid", 2, true},
                                           JacobianCase{"stereo5", 2, true},
                                           JacobianCase{"stereo3", 2, true},
                                           JacobianCase{"stereo3", 2, false},
                                           JacobianCase{"free_rotation", 3, true}));

}  // namespace
}  // namespace flexvo
