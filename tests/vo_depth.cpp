// Depth mapping tests: kernel parity against the CPU references, the fusion equations against
// hand-computed values, static stereo on Middlebury 2014, propagation of true depth.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "reference/depth_reference.h"
#include "runtime/error.h"
#include "support/test_support.h"
#include "vo/eval/depth_eval.h"
#include "vo/frame.h"
#include "vo/io/dataset.h"
#include "vo/keyframe_points.h"
#include "vo/mapper.h"
#include "vo/synth/synth.h"

namespace flexvo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A scene of textured rectangles, ray cast on the CPU (exact depth, 3x3 supersampled shading).
struct Quad {
  Eigen::Vector3d centre, u, v;  // u, v: orthogonal unit axes in the plane
  double half_u, half_v;
  double cell_m;  // texture cell size
  uint32_t seed;
};

double hash01(int64_t x, int64_t y, uint32_t seed) {
  uint64_t h = uint64_t(x) * 0x9E3779B97F4A7C15ull ^ (uint64_t(y) + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull;
  h ^= seed * 0x94D049BB133111EBull;
  h ^= h >> 31;
  h *= 0xD6E8FEDA5C4C6B17ull;
  h ^= h >> 29;
  return double(h >> 11) / double(1ull << 53);
}

// Smooth value noise, two octaves, in [0, 1].
double texture(const Quad& q, double a, double b) {
  double sum = 0, norm = 0, scale = 1.0 / q.cell_m, amp = 1.0;
  for (int o = 0; o < 2; ++o) {
    const double x = a * scale, y = b * scale;
    const int64_t x0 = int64_t(std::floor(x)), y0 = int64_t(std::floor(y));
    double fx = x - x0, fy = y - y0;
    fx = fx * fx * (3 - 2 * fx);
    fy = fy * fy * (3 - 2 * fy);
    const uint32_t s = q.seed + 17u * o;
    const double v = (hash01(x0, y0, s) * (1 - fx) + hash01(x0 + 1, y0, s) * fx) * (1 - fy) +
                     (hash01(x0, y0 + 1, s) * (1 - fx) + hash01(x0 + 1, y0 + 1, s) * fx) * fy;
    sum += amp * v;
    norm += amp;
    scale *= 2.7;
    amp *= 0.5;
  }
  return sum / norm;
}

struct Scene {
  std::vector<Quad> quads;
  // Nearest hit along the ray (origin o, direction d): ray parameter and intensity.
  bool cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t_out,
            double* value) const {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& q : quads) {
      const Eigen::Vector3d n = q.u.cross(q.v);
      const double den = n.dot(d);
      if (std::abs(den) < 1e-12) continue;
      const double t = n.dot(q.centre - o) / den;
      if (t <= 1e-6 || t >= best) continue;
      const Eigen::Vector3d p = o + t * d - q.centre;
      const double a = p.dot(q.u), b = p.dot(q.v);
      if (std::abs(a) > q.half_u || std::abs(b) > q.half_v) continue;
      best = t;
      if (value) *value = 25.0 + 210.0 * texture(q, a, b);
    }
    *t_out = best;
    return std::isfinite(best);
  }
};

Scene test_scene() {
  Scene s;
  // Back wall, a slanted side wall and a box-like occluder in front.
  s.quads.push_back({{0, 0, 4.0}, {1, 0, 0}, {0, 1, 0}, 6, 4, 0.15, 1});
  s.quads.push_back({{-1.2, 0, 2.8}, Eigen::Vector3d(0.5, 0, 0.866).normalized(), {0, 1, 0}, 1.0,
                     2, 0.1, 2});
  s.quads.push_back({{0.35, 0.1, 2.0}, {1, 0, 0}, {0, 1, 0}, 0.3, 0.25, 0.07, 3});
  return s;
}

// Renders the image (8-bit) and true inverse depth of a pinhole camera at world_from_cam.
void render(const Scene& scene, const CameraCalibration& cam, const Eigen::Isometry3d& world_from_cam,
            cv::Mat* image, cv::Mat* idepth) {
  *image = cv::Mat(cam.height, cam.width, CV_8UC1);
  *idepth = cv::Mat(cam.height, cam.width, CV_32F);
  const Eigen::Vector3d o = world_from_cam.translation();
  const Eigen::Matrix3d R = world_from_cam.linear();
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double acc = 0;
      int n = 0;
      for (int sy = -1; sy <= 1; ++sy)
        for (int sx = -1; sx <= 1; ++sx) {
          const Eigen::Vector3d ray((x + sx / 3.0 - cam.cx) / cam.fx, (y + sy / 3.0 - cam.cy) / cam.fy,
                                    1.0);
          double t, v = 128;
          if (scene.cast(o, R * ray, &t, &v)) {
            acc += v;
            ++n;
          }
        }
      image->at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(n ? acc / n : 128.0);
      const Eigen::Vector3d ray((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0);
      double t;
      // The ray has z = 1 in the camera, so the ray parameter is the depth z.
      idepth->at<float>(y, x) = scene.cast(o, R * ray, &t, nullptr) ? float(1.0 / t) : kNaN;
    }
}

// Principal points off the centre, so that no kernel can rely on a centred one.
Rig stereo_rig(int width, int height, double f, double baseline) {
  Rig rig = test::parallel_stereo_rig(width, height, f, baseline);
  for (auto& cam : rig.cameras) {
    cam.cx += 0.3;
    cam.cy -= 0.2;
  }
  return rig;
}

struct Frames {
  std::vector<cv::Mat> images, idepth;
};

Frames render_rig(const Scene& scene, const Rig& rig, const Eigen::Isometry3d& world_from_rig) {
  Frames f;
  for (const auto& cam : rig.cameras) {
    cv::Mat im, d;
    render(scene, cam, world_from_rig * cam.rig_from_cam, &im, &d);
    f.images.push_back(im);
    f.idepth.push_back(d);
  }
  return f;
}

struct Gpu {
  vk::Context& ctx = test::context();
  vk::ImageOps ops{ctx};
  std::unique_ptr<GpuFrame> frame(const Rig& rig, const std::vector<cv::Mat>& images,
                                  int levels = 2) {  // the mapper reads levels 0 and 1
    auto f = std::make_unique<GpuFrame>(ctx, ops, rig, levels);
    vk::Stream s(ctx);
    f->upload_and_record(s, images);
    s.submit_and_wait();
    return f;
  }
};

std::vector<Eigen::Isometry3d> rest_poses(const Rig& rig) {
  std::vector<Eigen::Isometry3d> out;
  for (int c = 0; c < rig.num_cameras(); ++c) out.push_back(rig.cam_from_rig(c));
  return out;
}

// The mapper's static pairs with the rig at rest (static stereo of the keyframe's own images).
std::vector<MapperPair> static_pairs_at_rest(const Mapper& mapper, const Rig& rig) {
  std::vector<MapperPair> out;
  for (const auto& p : mapper.pairs().static_pairs)
    out.push_back({p, rig.cam_from_rig(p.frame_cam) * rig.cam_from_rig(p.key_cam).inverse()});
  return out;
}

Eigen::Isometry3d moved_rig() {
  Eigen::Isometry3d world_from_rig = Eigen::Isometry3d::Identity();
  world_from_rig.linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.2, 1, 0.1).normalized())
                                .toRotationMatrix();
  world_from_rig.translation() = Eigen::Vector3d(0.07, 0.015, 0.06);
  return world_from_rig;
}

// The 157x101 stereo rig's keyframe at the origin and a frame at moved_rig(), of test_scene().
struct KeyAndMoved {
  Rig rig = stereo_rig(157, 101, 140, 0.12);
  Eigen::Isometry3d world_from_f = moved_rig();
  Frames key, cur;
};
KeyAndMoved key_and_moved() {
  KeyAndMoved k;
  const Scene scene = test_scene();
  k.key = render_rig(scene, k.rig, Eigen::Isometry3d::Identity());
  k.cur = render_rig(scene, k.rig, k.world_from_f);
  return k;
}

// Compares the search kernel's observations with the reference; returns OK observations.
size_t expect_search_parity(const Mapper& mapper, bool static_stereo) {
  const auto obs = mapper.download_observations();
  const auto key_i = mapper.download_key_intensity();
  const auto key_g = mapper.download_key_gradient();
  // Static stereo reads the keyframe's own images.
  const auto frame_i = static_stereo ? key_i : mapper.download_frame_intensity();
  const auto state = mapper.download_state();
  const auto pairs = mapper.last_pairs();
  const auto& cams = mapper.cameras();
  reference::SearchInputs in{&key_i, &key_g, &frame_i, &state, &cams, &pairs};
  const auto ref = reference::depth_search(in, mapper.search_params());
  EXPECT_EQ(ref.size(), obs.size());
  size_t status_diff = 0, best_diff = 0, ties = 0, ok = 0, searched = 0, pos_bad = 0;
  double max_pos = 0, max_rel_d = 0, max_rel_v = 0;
  for (size_t i = 0; i < ref.size() && i < obs.size(); ++i) {
    const auto& r = ref[i];
    const auto& g = obs[i];
    if (r.best >= 0) ++searched;
    if (i % 5000 == 0)
      test::diagf("  obs %zu: ref status %d best %d ssd %.3f runner %.3f steps %d | gpu %d %d\n", i,
                  r.status, r.best, r.best_ssd, r.runner_up, r.steps, g.status, g.best);
    // A near tie of two SSDs (float vs double) may pick either sample: not a disagreement.
    // Float error of one SSD: sample positions ~600 px carry ~4e-5 px of rounding, times
    // gradients up to ~50 per px gives ~2e-3 per sample, so 2 * sum|d| * 2e-3 ~ 4e-4 of an
    // SSD of ~500 (|d| ~ 10); the keyframe samples sit at fractional offsets (1 / scale).
    auto near_tie = [](double best, double runner_up) {
      return runner_up - best <= 5e-4 * best + 1e-3;
    };
    // (of the coarse pass too, where there was one: it picks the fine pass's segment)
    const bool tie = r.best >= 0 && (near_tie(r.best_ssd, r.runner_up) ||
                                     near_tie(r.coarse_best_ssd, r.coarse_runner_up));
    if (tie) ++ties;
    if (r.status != g.status) {
      if (!tie) ++status_diff;
      if (!tie && status_diff < 10)
        test::diagf("  status diff at %zu: ref %d best %d ssd %.3f steps %d | gpu %d best %d\n", i,
                    r.status, r.best, r.best_ssd, r.steps, g.status, g.best);
      continue;
    }
    if (r.best >= 0 && r.best != g.best && !tie) {
      ++best_diff;
      test::diagf(
          "  argmin diff at %zu: status %d ref best %d ssd %.4f runner %.4f steps %d, gpu "
          "best %d pos %.4f ref pos %.4f\n",
          i, r.status, r.best, r.best_ssd, r.runner_up, r.steps, g.best, g.position_px, r.position);
    }
    if (r.status != FLEXVO_OBS_OK || r.best != g.best) continue;
    ++ok;
    const double dp = std::abs(r.position - g.position_px);
    max_pos = std::max(max_pos, dp);
    if (dp > 1e-3) ++pos_bad;
    // Relative, except near the point at infinity where 1/z itself is ~0.
    max_rel_d = std::max(max_rel_d, std::abs(g.idepth - r.idepth) / std::max(r.idepth, 1e-2));
    max_rel_v = std::max(max_rel_v, std::abs(g.var - r.var) / r.var);
  }
  test::diagf(
      "search parity: %zu searched, %zu ok, status diffs %zu, argmin diffs %zu, ties %zu, "
      "subpixel max %.2e px (%zu > 1e-3), idepth rel %.2e, var rel %.2e\n",
      searched, ok, status_diff, best_diff, ties, max_pos, pos_bad, max_rel_d, max_rel_v);
  EXPECT_GT(ok, 100u);
  // Decisions at a threshold (gradient, clipping, ambiguity ratio) may flip between float
  // and double for a handful of pixels; argmin and subpixel must agree everywhere else.
  EXPECT_LE(status_diff, searched / 1000 + 2);
  EXPECT_EQ(best_diff, 0u);
  EXPECT_LE(pos_bad, ok / 2000 + 1);
  EXPECT_LT(max_rel_d, 1e-3);
  return ok;
}

// Bit for bit (NaN payloads included): two kernels meant to compute the same states.
void expect_states_equal(const std::vector<gpu::DepthState>& a,
                         const std::vector<gpu::DepthState>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  size_t diff = 0, valid = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    diff += std::memcmp(&a[i], &b[i], sizeof(gpu::DepthState)) != 0;
    valid += b[i].validity > 0;
  }
  test::diagf("%s: %zu of %zu states differ (%zu valid)\n", what, diff, a.size(), valid);
  EXPECT_GT(valid, 0u) << what;
  EXPECT_EQ(diff, 0u) << what;
}

void expect_states_near(const std::vector<gpu::DepthState>& gpu_state,
                        const std::vector<gpu::DepthState>& ref, double rel, const char* what) {
  ASSERT_EQ(gpu_state.size(), ref.size());
  size_t valid = 0, validity_diff = 0, bad = 0;
  double max_d = 0, max_v = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    const auto& g = gpu_state[i];
    const auto& r = ref[i];
    if ((g.validity > 0) != (r.validity > 0) || g.blacklist != r.blacklist) {
      ++validity_diff;
      continue;
    }
    if (r.validity <= 0) continue;
    ++valid;
    const double dd = std::abs(double(g.idepth) - r.idepth) / std::abs(double(r.idepth));
    const double dv = std::abs(double(g.var) - r.var) / std::abs(double(r.var));
    max_d = std::max(max_d, dd);
    max_v = std::max(max_v, dv);
    if (dd > rel || dv > rel) ++bad;
  }
  test::diagf(
      "%s parity: %zu valid, %zu validity/blacklist diffs, mean rel max %.2e, var rel max "
      "%.2e\n",
      what, valid, validity_diff, max_d, max_v);
  EXPECT_GT(valid, 0u);
  EXPECT_EQ(validity_diff, 0u);
  EXPECT_EQ(bad, 0u);
}

// Fuses the mapper's observations into its states: the full fusion against the reference, and
// the fusion of the listed pixels alone, from the same states, bit for bit against the full one
// (the mapper is left with those states). Returns the states the fusion made.
std::vector<gpu::DepthState> expect_fusions_match(Mapper& mapper, const std::string& what) {
  const auto before = mapper.download_state();
  const auto obs = mapper.download_observations();
  mapper.fuse();
  const auto fused = mapper.download_state();
  expect_states_near(fused,
                     reference::depth_fuse(before, mapper.cameras(), mapper.last_pairs(), obs,
                                           mapper.fuse_params()),
                     1e-5, ("fusion (" + what + ")").c_str());
  mapper.upload_state(before);
  mapper.fuse_listed();
  expect_states_equal(mapper.download_state(), fused, ("listed fusion (" + what + ")").c_str());
  return fused;
}

TEST(DepthFusion, EquationsMatchHandComputedValues) {
  gpu::DepthFuseParams p{};
  p.outlier_sigmas = 2;
  p.fail_var_factor = 1.1f;
  p.max_var = 1;
  p.max_validity = 20;
  p.max_blacklist = 8;
  auto ob = [](float d, float v) { return gpu::DepthObs{d, v, 0, FLEXVO_OBS_OK, 0}; };
  // Prior N(0.5, 0.01). Products (eq. 15) with N(0.52, 0.02) and N(0.49, 0.015):
  //   d = (0.5*0.02 + 0.52*0.01)/0.03 = 0.506667, v = 0.0002/0.03 = 0.006667,
  //   w = N(0.5; 0.52, 0.03) = exp(-0.0004/0.06)/sqrt(2 pi 0.03) = 2.287990;
  //   d = (0.5*0.015 + 0.49*0.01)/0.025 = 0.496, v = 0.006, w = N(0.5; 0.49, 0.025) = 2.518091.
  // Merge (eq. 16): d = (2.287990*0.506667 + 2.518091*0.496)/4.806081 = 0.5010780,
  //   v = sum w_i/w (v_i + (d_i - d)^2) = 0.006345754.
  const gpu::DepthState prior{0.5f, 0.01f, 3, 0};
  const auto two = reference::depth_fuse_pixel(prior, {ob(0.52f, 0.02f), ob(0.49f, 0.015f)}, p);
  EXPECT_NEAR(two.idepth, 0.5010780, 2e-7);
  EXPECT_NEAR(two.var, 0.006345754, 2e-9);
  EXPECT_EQ(two.validity, 5);
  // Adding N(0.505, 0.03): product d = 0.50125, v = 0.0075, w = 1.994088; merged
  // d = 0.5011284, v = 0.006684232.
  const auto three = reference::depth_fuse_pixel(
      prior, {ob(0.52f, 0.02f), ob(0.49f, 0.015f), ob(0.505f, 0.03f)}, p);
  EXPECT_NEAR(three.idepth, 0.5011284, 2e-7);
  EXPECT_NEAR(three.var, 0.006684232, 2e-9);
  // New pixel: initialised from the best observation N(0.49, 0.015), fused with N(0.52, 0.02):
  // d = 0.5028571, v = 0.008571429.
  const auto fresh = reference::depth_fuse_pixel({0, 0, 0, 0}, {ob(0.52f, 0.02f), ob(0.49f, 0.015f)}, p);
  EXPECT_NEAR(fresh.idepth, 0.5028571, 2e-7);
  EXPECT_NEAR(fresh.var, 0.008571429, 2e-9);
  EXPECT_EQ(fresh.validity, 2);
  // An outlier against a confident prior leaves it in place and is counted.
  const auto out = reference::depth_fuse_pixel({0.5f, 0.0001f, 10, 0}, {ob(0.8f, 0.0001f)}, p);
  EXPECT_FLOAT_EQ(out.idepth, 0.5f);
  EXPECT_NEAR(out.var, 0.00011, 1e-9);
  EXPECT_EQ(out.blacklist, 1);
  // With correlated observations (c = 0.5) the update leaves at least 0.5 times its most
  // certain observation's variance, 0.5 * 0.015 = 0.0075 (above both merges), and the same mean.
  // A new pixel's merge (0.008571429) is above its floor and stays.
  gpu::DepthFuseParams pc = p;
  pc.obs_correlation = 0.5f;
  const auto two_c = reference::depth_fuse_pixel(prior, {ob(0.52f, 0.02f), ob(0.49f, 0.015f)}, pc);
  EXPECT_NEAR(two_c.idepth, 0.5010780, 2e-7);
  EXPECT_NEAR(two_c.var, 0.0075, 2e-9);
  const auto three_c = reference::depth_fuse_pixel(
      prior, {ob(0.52f, 0.02f), ob(0.49f, 0.015f), ob(0.505f, 0.03f)}, pc);
  EXPECT_NEAR(three_c.var, 0.0075, 2e-9);
  const auto fresh_c =
      reference::depth_fuse_pixel({0, 0, 0, 0}, {ob(0.52f, 0.02f), ob(0.49f, 0.015f)}, pc);
  EXPECT_NEAR(fresh_c.var, 0.008571429, 2e-9);

  // The kernel on the same pixels: a 3-camera rig, camera 0 of the keyframe sees all three.
  Rig rig = stereo_rig(4, 3, 10, 0.1);
  rig.cameras.push_back(rig.cameras[1]);
  MapperOptions opt;
  opt.pairs = "0-0,0-1,0-2";
  opt.outlier_sigmas = 2;
  opt.fail_var_factor = 1.1;
  opt.max_var = 1;
  std::vector<MapperPair> pairs;
  for (int j = 0; j < 3; ++j) pairs.push_back({{0, j}, Eigen::Isometry3d::Identity()});
  const size_t n = 12;  // pixels of camera 0
  std::vector<gpu::DepthObs> obs(3 * n, gpu::DepthObs{0, 0, 0, FLEXVO_OBS_SKIPPED, -1});
  std::vector<gpu::DepthState> state(3 * n, gpu::DepthState{0, 0, 0, 0});
  // pixel 0: prior + two; pixel 1: prior + three; pixel 2: new pixel; pixel 3: outlier.
  state[0] = prior;
  obs[0] = ob(0.52f, 0.02f);
  obs[n] = ob(0.49f, 0.015f);
  state[1] = prior;
  obs[1] = ob(0.52f, 0.02f);
  obs[n + 1] = ob(0.49f, 0.015f);
  obs[2 * n + 1] = ob(0.505f, 0.03f);
  obs[2] = ob(0.52f, 0.02f);
  obs[n + 2] = ob(0.49f, 0.015f);
  state[3] = {0.5f, 0.0001f, 10, 0};
  obs[3] = ob(0.8f, 0.0001f);
  // The kernel's fusion of these states and observations with `o`.
  auto fuse_on_device = [&](const MapperOptions& o) {
    Mapper m(test::context(), rig, o);
    m.search(nullptr, pairs);  // sets up the pair records
    m.upload_state(state);
    m.upload_observations(obs);
    m.fuse();
    return m.download_state();
  };
  const auto g = fuse_on_device(opt);
  EXPECT_NEAR(g[0].idepth, 0.5010780, 1e-6);
  EXPECT_NEAR(g[0].var / 0.006345754, 1.0, 1e-5);
  EXPECT_NEAR(g[1].idepth, 0.5011284, 1e-6);
  EXPECT_NEAR(g[1].var / 0.006684232, 1.0, 1e-5);
  EXPECT_NEAR(g[2].idepth, 0.5028571, 1e-6);
  EXPECT_NEAR(g[2].var / 0.008571429, 1.0, 1e-5);
  EXPECT_EQ(g[2].validity, 2);
  EXPECT_FLOAT_EQ(g[3].idepth, 0.5f);
  EXPECT_EQ(g[3].blacklist, 1);
  // The kernel's correlation floor on the same pixels.
  opt.obs_correlation = 0.5;
  const auto gc = fuse_on_device(opt);
  EXPECT_NEAR(gc[0].idepth, 0.5010780, 1e-6);
  EXPECT_NEAR(gc[0].var / 0.0075, 1.0, 1e-5);
  EXPECT_NEAR(gc[1].var / 0.0075, 1.0, 1e-5);
  EXPECT_NEAR(gc[2].var / 0.008571429, 1.0, 1e-5);
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// The search reads the intensities as row pairs (depth_pack_rows.comp): every word of levels 0
// and 1 must hold the pyramid's pixel and the one below it exactly (the last row twice), on
// sizes whose rows end inside a column of FLEXVO_PACK_ROWS and whose level 1 is odd.
TEST(DepthKernels, RowPairsHoldThePyramidExactly) {
  Gpu gpu;
  const Rig rig = stereo_rig(157, 101, 140, 0.12);
  const Frames key = render_rig(test_scene(), rig, Eigen::Isometry3d::Identity());
  auto frame = gpu.frame(rig, key.images, 3);
  Mapper mapper(gpu.ctx, rig, MapperOptions{});
  mapper.set_keyframe(*frame, rest_poses(rig));
  const auto rows = mapper.download_key_rows();
  size_t compared = 0, wrong = 0, fractional = 0;
  for (int c = 0; c < rig.num_cameras(); ++c) {
    const HostPyramid pyr = download_pyramid(frame->pyramid(c));
    const auto& cam = mapper.cameras()[c];
    for (int level = 0; level < 2; ++level) {
      const int w = int(pyr.sizes[level].width), h = int(pyr.sizes[level].height);
      const uint32_t dst = level == 0 ? cam.offset : cam.offset1;
      const float* img = pyr.intensity.data() + pyr.offsets[level];
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const uint32_t word = rows[dst + size_t(y) * w + x];
          const float top = float(word & 0xffffu) / 64.0f, below = float(word >> 16) / 64.0f;
          const float want_below = img[size_t(std::min(y + 1, h - 1)) * w + x];
          wrong += top != img[size_t(y) * w + x] || below != want_below;
          fractional += level == 1 && img[size_t(y) * w + x] != std::floor(img[size_t(y) * w + x]);
          ++compared;
        }
    }
  }
  EXPECT_EQ(compared, size_t(2 * (157 * 101 + 78 * 50)));
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(fractional, 1000u) << "level 1 should hold fractional intensities";
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

// The regularisation kernel slides one window down a column of FLEXVO_REGULARISE_ROWS pixels;
// every radius it takes, on heights that end inside such a column (61 x 45 and 61 x 19 rows
// against 16), must give the reference's states: smoothing, removal and filling.
TEST(DepthKernels, RegularisationMatchesReferenceAtEveryRadius) {
  Gpu gpu;
  for (const int height : {45, 19}) {
    const Rig rig = stereo_rig(61, height, 60, 0.1);
    const size_t n = size_t(61) * height;
    // Blobs of estimates around two depths with gaps (holes to fill) and strays (to remove).
    std::vector<gpu::DepthState> state(2 * n, gpu::DepthState{0, 0, 0, 0});
    uint32_t seed = 12345;
    auto next = [&seed] { return (seed = seed * 1664525u + 1013904223u) >> 8; };
    for (size_t i = 0; i < state.size(); ++i) {
      const int x = int(i % 61), y = int((i % n) / 61);
      const bool blob = ((x / 7) + (y / 5)) % 3 != 0;
      const uint32_t r = next();
      if ((blob && r % 10 < 8) || (!blob && r % 10 == 0)) {
        const float base = (x / 7) % 2 ? 0.5f : 0.8f;
        state[i] = {base + 0.01f * float(r % 100) / 100.0f, 1e-4f * float(1 + r % 7), 1 + int(r % 5), 0};
      }
    }
    for (int radius = 1; radius <= 4; ++radius) {
      MapperOptions opt;
      opt.pairs = "L2L";
      opt.regularise_radius = radius;
      Mapper mapper(gpu.ctx, rig, opt);
      mapper.upload_state(state);
      mapper.regularise();
      const auto want = reference::depth_regularise(state, mapper.cameras(), mapper.regularise_params());
      const auto got = mapper.download_state();
      size_t changed = 0;
      for (size_t i = 0; i < state.size(); ++i)
        changed += want[i].validity != state[i].validity || want[i].idepth != state[i].idepth;
      EXPECT_GT(changed, n / 4) << "radius " << radius << ": the case does not exercise the kernel";
      const std::string what = "regularisation, radius " + std::to_string(radius) + ", height " +
                               std::to_string(height);
      expect_states_near(got, want, 1e-5, what.c_str());
    }
  }
  EXPECT_EQ(test::context().validation_message_count(), 0u);
}

TEST(DepthKernels, SearchFusionRegularisationMatchReference) {
  Gpu gpu;
  const Scene scene = test_scene();
  const Rig rig = stereo_rig(157, 101, 140, 0.12);  // sizes not multiples of the workgroup
  const Frames key = render_rig(scene, rig, Eigen::Isometry3d::Identity());
  const Eigen::Isometry3d world_from_f = moved_rig();
  const Frames cur = render_rig(scene, rig, world_from_f);
  auto key_frame = gpu.frame(rig, key.images);
  auto cur_frame = gpu.frame(rig, cur.images);
  MapperOptions opt;
  opt.pairs = "all+S";
  Mapper mapper(gpu.ctx, rig, opt);
  mapper.set_keyframe(*key_frame, rest_poses(rig));

  // 1. New pixels (full range), static stereo then dynamic pairs.
  const std::vector<MapperPair> stat = static_pairs_at_rest(mapper, rig);
  std::vector<MapperPair> dyn;
  const Eigen::Isometry3d rigf_from_rigk = world_from_f.inverse();
  for (const auto& p : mapper.pairs().dynamic_pairs)
    dyn.push_back({p, rig.cam_from_rig(p.frame_cam) * rigf_from_rigk *
                          rig.cam_from_rig(p.key_cam).inverse()});
  mapper.search(nullptr, stat);
  expect_search_parity(mapper, true);
  mapper.search(cur_frame.get(), dyn);
  expect_search_parity(mapper, false);
  {
    // Observations are right within their own uncertainty: the variance model (photometric +
    // geometric disparity error) is calibrated. Small baselines at this size limit the
    // relative accuracy, not the search.
    const auto o = mapper.download_observations();
    for (const auto& pr : mapper.last_pairs()) {
      size_t n = 0, good = 0, amb = 0, bad = 0, sig2 = 0;
      const auto& gt = key.idepth[pr.key_cam];
      for (int y = 0; y < gt.rows; ++y)
        for (int x = 0; x < gt.cols; ++x) {
          const auto& ob = o[pr.obs_offset + y * gt.cols + x];
          amb += ob.status == FLEXVO_OBS_AMBIGUOUS;
          bad += ob.status == FLEXVO_OBS_BAD_MATCH;
          if (ob.status != FLEXVO_OBS_OK) continue;
          ++n;
          good += std::abs(gt.at<float>(y, x) / ob.idepth - 1) < 0.03;
          sig2 += std::abs(gt.at<float>(y, x) - ob.idepth) < 2 * std::sqrt(ob.var);
        }
      test::diagf(
          "  pair %u-%u: %zu ok, %.3f within 3%%, %.3f within 2 sigma, %zu ambiguous, %zu "
          "bad\n",
          pr.key_cam, pr.frame_cam, n, double(good) / n, double(sig2) / n, amb, bad);
      EXPECT_GE(double(sig2) / n, 0.9);
    }
  }

  // 2. Fusion of those observations into an empty state, then regularisation. The fusion of the
  // listed pixels alone (an update's) gives the same states bit for bit; with all+S every camera
  // is the key camera of several pairs, so a pixel is in several lists.
  const auto fused = expect_fusions_match(mapper, "new pixels");
  mapper.upload_state(fused);
  mapper.regularise();
  const auto reg = mapper.download_state();
  expect_states_near(reg, reference::depth_regularise(fused, mapper.cameras(),
                                                      mapper.regularise_params()),
                     1e-5, "regularisation");

  // 3. With a prior: search in D +- 2 sigma, fusion with product-then-merge.
  mapper.search(cur_frame.get(), dyn);
  const size_t ok = expect_search_parity(mapper, false);
  EXPECT_GT(ok, 1000u);
  expect_fusions_match(mapper, "prior");

  // The estimates themselves are right: accuracy on this clean scene.
  for (int c = 0; c < 2; ++c) {
    const auto e = evaluate_depth(mapper.inverse_depth(c), key.idepth[c], key.images[c]);
    test::diagf(
        "synthetic cam%d after 2 frames: accuracy@3/5%% %.3f/%.3f, coverage %.3f, "
        "recall@3%% %.3f\n",
        c, e.accuracy[2], e.accuracy[4], e.coverage, e.recall[2]);
    EXPECT_GT(e.accuracy[4], 0.85);  // 157 px wide, 5-19 cm baselines: ~2-8 px disparity
  }
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

// The search lists' dispatches run in rows of FLEXVO_SEARCH_ROW_GROUPS workgroups: a static
// stereo whose list without prior holds more than one row (every pixel of a first static stereo
// is without prior) searches and fuses every listed pixel as the reference does, and the listed
// fusion gives the full fusion's states bit for bit.
TEST(DepthKernels, ListsOfSeveralRowsMatchReference) {
  Gpu gpu;
  const Scene scene = test_scene();
  const Rig rig = stereo_rig(397, 259, 350, 0.12);  // sizes not multiples of the workgroup
  const Frames key = render_rig(scene, rig, Eigen::Isometry3d::Identity());
  auto key_frame = gpu.frame(rig, key.images);
  MapperOptions opt;
  opt.pairs = "L2L+S";
  Mapper mapper(gpu.ctx, rig, opt);
  mapper.set_keyframe(*key_frame, rest_poses(rig));
  mapper.search(nullptr, static_pairs_at_rest(mapper, rig));
  expect_search_parity(mapper, true);
  const auto obs = mapper.download_observations();
  const size_t row = size_t(FLEXVO_SEARCH_ROW_GROUPS) * FLEXVO_SEARCH_GROUP;
  for (const auto& pr : mapper.last_pairs()) {
    const auto& cam = rig.cameras[pr.key_cam];
    size_t listed = 0;
    for (size_t i = 0; i < size_t(cam.width) * cam.height; ++i) {
      const int st = obs[pr.obs_offset + i].status;
      listed += st == FLEXVO_OBS_OK || st == FLEXVO_OBS_AMBIGUOUS || st == FLEXVO_OBS_BAD_MATCH;
    }
    test::diagf("pair %u-%u: %zu pixels listed (a row is %zu)\n", pr.key_cam, pr.frame_cam,
                listed, row);
    EXPECT_GT(listed, row);
  }
  expect_fusions_match(mapper, "lists of several rows");
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

// mapper.select_rows: however many rows of a column each invocation of the select pass works
// through (1, as on a GPU; 3, which leaves a partial block at the bottom of a 101-row image; 8,
// lavapipe's choice), a first keyframe (its brightness probe samples every few pixels) and an
// update give the same observations, states and work counters bit for bit.
TEST(DepthKernels, SelectRowsGiveTheSameResults) {
  Gpu gpu;
  const KeyAndMoved km = key_and_moved();
  const Rig& rig = km.rig;
  const Eigen::Isometry3d& world_from_f = km.world_from_f;
  auto key_frame = gpu.frame(rig, km.key.images);
  auto cur_frame = gpu.frame(rig, km.cur.images);
  struct Result {
    std::vector<gpu::DepthObs> obs;
    std::vector<gpu::DepthState> init, update;
    std::map<std::string, double> counters;
  };
  auto run = [&](int rows) {
    MapperOptions opt;
    opt.pairs = "all+S";
    opt.select_rows = rows;
    Mapper mapper(gpu.ctx, rig, opt);
    Result r;
    mapper.initialise(*key_frame, rest_poses(rig));
    r.init = mapper.download_state();
    mapper.update(*cur_frame, world_from_f.inverse(), rest_poses(rig));
    r.obs = mapper.download_observations();
    r.update = mapper.download_state();
    r.counters = mapper.counters();
    return r;
  };
  const Result one = run(1);
  size_t searched = 0;
  for (const auto& o : one.obs) searched += o.status != FLEXVO_OBS_SKIPPED;
  EXPECT_GT(searched, 1000u);
  for (const int rows : {3, 8, 0}) {
    const Result r = run(rows);
    SCOPED_TRACE("select_rows " + std::to_string(rows));
    ASSERT_EQ(r.obs.size(), one.obs.size());
    EXPECT_EQ(std::memcmp(r.obs.data(), one.obs.data(), one.obs.size() * sizeof(one.obs[0])), 0);
    ASSERT_EQ(r.init.size(), one.init.size());
    EXPECT_EQ(std::memcmp(r.init.data(), one.init.data(), one.init.size() * sizeof(one.init[0])),
              0);
    ASSERT_EQ(r.update.size(), one.update.size());
    EXPECT_EQ(
        std::memcmp(r.update.data(), one.update.data(), one.update.size() * sizeof(one.update[0])),
        0);
    for (const auto& [name, value] : one.counters)
      if (name.rfind("map_", 0) == 0) {
        EXPECT_EQ(r.counters.at(name), value) << name;
      }
  }
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

// mapper.min_epl_gradient_new: a pixel without prior needs more gradient along its line before
// its whole line is searched; the kernel and the reference skip the same pixels.
TEST(DepthKernels, GradientThresholdForNewPixelsMatchesReference) {
  Gpu gpu;
  const Scene scene = test_scene();
  const Rig rig = stereo_rig(157, 101, 140, 0.12);
  const Frames key = render_rig(scene, rig, Eigen::Isometry3d::Identity());
  auto key_frame = gpu.frame(rig, key.images);
  auto searched = [&](double threshold) {
    MapperOptions opt;
    opt.pairs = "all+S";
    opt.min_epl_gradient_new = threshold;
    Mapper mapper(gpu.ctx, rig, opt);
    mapper.set_keyframe(*key_frame, rest_poses(rig));
    mapper.search(nullptr, static_pairs_at_rest(mapper, rig));
    expect_search_parity(mapper, true);
    size_t n = 0;
    for (const auto& o : mapper.download_observations()) n += o.status != FLEXVO_OBS_SKIPPED;
    return n;
  };
  const size_t all = searched(1.0), strict = searched(8.0);
  test::diagf("pixels searched: %zu with threshold 1, %zu with 8\n", all, strict);
  EXPECT_GT(strict, 0u);
  EXPECT_LT(double(strict), 0.9 * double(all));
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

// mapper.fit_brightness: cameras whose exposures differ (camera 1 of the keyframe 0.9 I + 5)
// and a frame whose exposure changed (camera 0 0.8 I + 12, camera 1 1.05 I - 4). The fit
// matches its reference, recovers the affine brightness of every pair (from the images'
// moments for the first static stereo, from the estimates' correspondences after it), and the
// searches find the depth they find without the changes; without the fit they do not. Where
// nothing changed, the fit finds gain 1 and bias 0. (The search's parity with the gain and
// bias is checked in the fitted runs.)
TEST(DepthKernels, BrightnessFitRecoversExposureChanges) {
  Gpu gpu;
  const KeyAndMoved km = key_and_moved();
  const Rig& rig = km.rig;
  const Frames &key = km.key, &cur = km.cur;
  const Eigen::Isometry3d& world_from_f = km.world_from_f;
  const double key_gain[2] = {1.0, 0.9}, key_bias[2] = {0.0, 5.0};
  const double cur_gain[2] = {0.8, 1.05}, cur_bias[2] = {12.0, -4.0};
  std::vector<cv::Mat> key_exposed(2), cur_exposed(2);
  for (int c = 0; c < 2; ++c) {
    key.images[c].convertTo(key_exposed[c], CV_8U, key_gain[c], key_bias[c]);
    cur.images[c].convertTo(cur_exposed[c], CV_8U, cur_gain[c], cur_bias[c]);
  }
  const Eigen::Isometry3d rigf_from_rigk = world_from_f.inverse();
  // Recall@3% of the OK observations of every pair of the last search.
  auto recall = [&](const Mapper& mapper) {
    const auto o = mapper.download_observations();
    size_t good = 0, n = 0;
    for (const auto& pr : mapper.last_pairs()) {
      const auto& gt = key.idepth[pr.key_cam];
      for (int y = 0; y < gt.rows; ++y)
        for (int x = 0; x < gt.cols; ++x) {
          const auto& ob = o[pr.obs_offset + y * gt.cols + x];
          if (!std::isfinite(gt.at<float>(y, x))) continue;
          ++n;
          good += ob.status == FLEXVO_OBS_OK && std::abs(gt.at<float>(y, x) / ob.idepth - 1) < 0.03;
        }
    }
    return double(good) / double(n);
  };
  // The fitted gain and bias of each pair against the reference and against the truth
  // (frame = gain * keyframe + bias, from the exposures above).
  auto expect_fit = [&](const Mapper& mapper, bool static_stereo, const double* kg, const double* kb,
                        const double* cg, const double* cb) {
    const auto key_i = mapper.download_key_intensity();
    const auto key_g = mapper.download_key_gradient();
    const auto frame_i = static_stereo ? key_i : mapper.download_frame_intensity();
    const auto state = mapper.download_state();
    auto pairs = mapper.last_pairs();
    // As a new mapper starts each pair's fit (nothing fitted for its cameras before).
    for (auto& pr : pairs) pr.gain = 1.0f, pr.bias = 0.0f;
    const auto& cams = mapper.cameras();
    reference::SearchInputs in{&key_i, &key_g, &frame_i, &state, &cams, &pairs};
    auto bp = mapper.brightness_params();
    bp.num_pairs = uint32_t(pairs.size());
    bp.use_moments = 1;  // Mapper::search falls back to the moments
    const auto ref = reference::depth_brightness(in, bp);
    ASSERT_EQ(ref.size(), mapper.last_pairs().size());
    for (size_t k = 0; k < ref.size(); ++k) {
      const auto& g = mapper.last_pairs()[k];
      const int i = int(g.key_cam), j = int(g.frame_cam);
      const double fg = static_stereo ? kg[j] : cg[j], fb = static_stereo ? kb[j] : cb[j];
      const double true_gain = fg / kg[i], true_bias = fb - true_gain * kb[i];
      test::diagf("  pair %d-%d: gain %.4f bias %.3f (reference %.4f %.3f, %s; true %.4f %.3f)\n",
                  i, j, g.gain, g.bias, ref[k].gain, ref[k].bias,
                  ref[k].from_correspondences ? "correspondences" : "moments", true_gain, true_bias);
      EXPECT_NEAR(g.gain, ref[k].gain, 1e-3);
      EXPECT_NEAR(g.bias, ref[k].bias, 0.1);
      EXPECT_EQ(ref[k].from_correspondences, !static_stereo);
      // The moments (the cameras see slightly different parts of the scene) within 4% and 5
      // intensity units at mid-grey, the correspondences within 1.5% and 1.5 units (measured:
      // 0.5% and 0.6 units; 3.3% and 4 units with the keyframe's own pixel values).
      const double gain_tol = static_stereo ? 0.04 : 0.015, grey_tol = static_stereo ? 5.0 : 1.5;
      EXPECT_NEAR(g.gain, true_gain, gain_tol * true_gain);
      EXPECT_NEAR(g.gain * 128 + g.bias, true_gain * 128 + true_bias, grey_tol);
    }
  };
  // Static stereo (no estimates yet: the images' moments), then a frame against its fused
  // estimates; recall@3% of each search.
  const double unit_gain[2] = {1.0, 1.0}, zero_bias[2] = {0.0, 0.0};
  auto run = [&](const std::vector<cv::Mat>& key_images, const std::vector<cv::Mat>& cur_images,
                 bool fit, bool exposed) {
    auto key_frame = gpu.frame(rig, key_images);
    auto cur_frame = gpu.frame(rig, cur_images);
    MapperOptions opt;
    opt.pairs = "all+S";
    opt.fit_brightness = fit;
    Mapper mapper(gpu.ctx, rig, opt);
    mapper.set_keyframe(*key_frame, rest_poses(rig));
    mapper.search(nullptr, static_pairs_at_rest(mapper, rig));
    if (fit) expect_fit(mapper, true, exposed ? key_gain : unit_gain, exposed ? key_bias : zero_bias,
                        nullptr, nullptr);
    if (fit) expect_search_parity(mapper, true);
    const double r_static = recall(mapper);
    mapper.fuse();
    mapper.regularise();
    std::vector<MapperPair> dyn;
    for (const auto& p : mapper.pairs().dynamic_pairs)
      dyn.push_back({p, rig.cam_from_rig(p.frame_cam) * rigf_from_rigk *
                            rig.cam_from_rig(p.key_cam).inverse()});
    mapper.search(cur_frame.get(), dyn);
    if (fit)
      expect_fit(mapper, false, exposed ? key_gain : unit_gain, exposed ? key_bias : zero_bias,
                 exposed ? cur_gain : unit_gain, exposed ? cur_bias : zero_bias);
    if (fit) expect_search_parity(mapper, false);
    return std::pair(r_static, recall(mapper));
  };
  const auto clean = run(key.images, cur.images, true, false);
  const auto fitted = run(key_exposed, cur_exposed, true, true);
  const auto unfitted = run(key_exposed, cur_exposed, false, true);
  test::diagf("recall@3%%, static / temporal: no exposure change %.3f / %.3f; changed, fitted "
              "%.3f / %.3f, not fitted %.3f / %.3f\n",
              clean.first, clean.second, fitted.first, fitted.second, unfitted.first,
              unfitted.second);
  EXPECT_GT(fitted.first, clean.first - 0.02);
  EXPECT_GT(fitted.second, clean.second - 0.03);
  EXPECT_LT(unfitted.first, fitted.first - 0.1);
  EXPECT_LT(unfitted.second, fitted.second - 0.1);
  // A map's first static stereo (Mapper::initialise): the probe's fit is taken where the
  // cameras differ, and where they agree the static stereo keeps gain 1 and bias 0 exactly.
  for (const bool exposed : {true, false}) {
    MapperOptions opt;
    opt.pairs = "all+S";
    Mapper mapper(gpu.ctx, rig, opt);
    mapper.initialise(*gpu.frame(rig, exposed ? key_exposed : key.images), rest_poses(rig));
    ASSERT_EQ(mapper.last_pairs().size(), 2u);
    for (const auto& g : mapper.last_pairs()) {
      const int i = int(g.key_cam), j = int(g.frame_cam);
      test::diagf("  initialise, %s: pair %d-%d gain %.4f bias %.3f\n",
                  exposed ? "exposed" : "unchanged", i, j, g.gain, g.bias);
      if (exposed) {
        const double true_gain = key_gain[j] / key_gain[i];
        EXPECT_NEAR(g.gain, true_gain, 0.015 * true_gain);
        EXPECT_NEAR(g.gain * 128 + g.bias, true_gain * 128 + key_bias[j] - true_gain * key_bias[i],
                    1.5);
      } else {
        EXPECT_EQ(g.gain, 1.0f);
        EXPECT_EQ(g.bias, 0.0f);
      }
    }
    EXPECT_EQ(mapper.counters().count("map_static_pixels_searched"), 1u);
  }
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

// Middlebury 2014 calib.txt: cam0=[f 0 cx; 0 f cy; 0 0 1], doffs, baseline (mm), width, height.
struct MiddleburyCalib {
  double f = 0, cx0 = 0, cy0 = 0, cx1 = 0, doffs = 0, baseline_mm = 0;
  int width = 0, height = 0;
};

MiddleburyCalib read_middlebury_calib(const std::filesystem::path& path) {
  std::ifstream in(path);
  MiddleburyCalib c;
  std::string line;
  while (std::getline(in, line)) {
    for (char& ch : line)
      if (ch == '[' || ch == ']' || ch == ';' || ch == '=') ch = ' ';
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    double a, b, cx, d, e, cy;
    if (key == "cam0") ss >> a >> b >> cx >> d >> e >> cy, c.f = a, c.cx0 = cx, c.cy0 = cy;
    if (key == "cam1") ss >> a >> b >> cx, c.cx1 = cx;
    if (key == "doffs") ss >> c.doffs;
    if (key == "baseline") ss >> c.baseline_mm;
    if (key == "width") ss >> c.width;
    if (key == "height") ss >> c.height;
  }
  return c;
}

// PFM (grey, "Pf"): rows stored bottom to top; a negative scale means little endian.
cv::Mat read_pfm(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  in.get();
  cv::Mat out(h, w, CV_32F);
  if (magic != "Pf" || scale >= 0) return cv::Mat();
  for (int y = h - 1; y >= 0; --y) in.read(reinterpret_cast<char*>(out.ptr<float>(y)), w * 4);
  return in ? out : cv::Mat();
}

// mapper.max_blacklist_new: a pixel without prior whose whole-range searches failed more often
// than that in this keyframe is skipped; one with a prior keeps the looser max_blacklist. The
// kernel and the reference skip the same pixels.
TEST(DepthKernels, FailedNewPixelsAreNotSearchedAgain) {
  Gpu gpu;
  const Rig rig = stereo_rig(157, 101, 140, 0.12);
  const Frames key = render_rig(test_scene(), rig, Eigen::Isometry3d::Identity());
  auto key_frame = gpu.frame(rig, key.images);
  MapperOptions opt;
  opt.pairs = "L2L+S";
  Mapper mapper(gpu.ctx, rig, opt);
  ASSERT_EQ(opt.max_blacklist_new, 1);
  mapper.set_keyframe(*key_frame, rest_poses(rig));
  // Stripes of 10 rows: no prior with blacklist 0, 1, 2, then true depth as a prior with
  // blacklist 2, one camera's pixels after the other's.
  auto state = mapper.download_state();
  const auto& cams = mapper.cameras();
  auto stripe = [](uint32_t y) { return int(y / 10) % 4; };
  for (size_t c = 0; c < cams.size(); ++c)
    for (uint32_t y = 0; y < cams[c].height; ++y)
      for (uint32_t x = 0; x < cams[c].width; ++x) {
        auto& st = state[cams[c].offset + y * cams[c].width + x];
        const int k = stripe(y);
        const float d = key.idepth[c].at<float>(int(y), int(x));
        st = k < 3 ? gpu::DepthState{0, 0, 0, k} : gpu::DepthState{d, 1e-4f, 5, 2};
      }
  mapper.upload_state(state);
  mapper.search(nullptr, static_pairs_at_rest(mapper, rig));
  expect_search_parity(mapper, true);
  size_t searched[4] = {0, 0, 0, 0};
  const auto obs = mapper.download_observations();
  for (const auto& pr : mapper.last_pairs()) {
    const auto& ci = cams[pr.key_cam];
    for (uint32_t y = 0; y < ci.height; ++y)
      for (uint32_t x = 0; x < ci.width; ++x) {
        const int st = obs[pr.obs_offset + y * ci.width + x].status;
        searched[stripe(y)] += st == FLEXVO_OBS_OK || st == FLEXVO_OBS_AMBIGUOUS ||
                               st == FLEXVO_OBS_BAD_MATCH;
      }
  }
  test::diagf("searched by stripe: %zu, %zu, %zu; with prior %zu\n", searched[0], searched[1],
              searched[2], searched[3]);
  EXPECT_GT(searched[0], 500u);
  EXPECT_GT(searched[1], 500u);
  EXPECT_EQ(searched[2], 0u) << "a new pixel that failed twice";
  EXPECT_GT(searched[3], 500u) << "a prior's limit is max_blacklist";
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

TEST(DepthStaticStereo, MiddleburyMotorcycleAccuracy) {
  FLEXVO_REQUIRE_DATA(dir, "middlebury2014_motorcycle_q");
  Gpu gpu;
  const auto calib = read_middlebury_calib(dir / "calib.txt");
  ASSERT_GT(calib.f, 0);
  std::vector<cv::Mat> images = {cv::imread((dir / "im0.png").string(), cv::IMREAD_GRAYSCALE),
                                 cv::imread((dir / "im1.png").string(), cv::IMREAD_GRAYSCALE)};
  ASSERT_FALSE(images[0].empty());
  const cv::Mat disp = read_pfm(dir / "disp0GT.pfm");
  ASSERT_FALSE(disp.empty());
  Rig rig;
  for (int c = 0; c < 2; ++c) {
    CameraCalibration cam;
    cam.name = "cam" + std::to_string(c);
    cam.width = images[c].cols;
    cam.height = images[c].rows;
    cam.fx = cam.fy = calib.f;
    cam.cx = c == 0 ? calib.cx0 : calib.cx1;
    cam.cy = calib.cy0;
    cam.rig_from_cam.translation() = Eigen::Vector3d(c * calib.baseline_mm / 1000.0, 0, 0);
    rig.cameras.push_back(cam);
  }
  // Truth: Z = baseline * f / (d + doffs), inverse depth in 1/m.
  cv::Mat truth(disp.size(), CV_32F);
  for (int y = 0; y < disp.rows; ++y)
    for (int x = 0; x < disp.cols; ++x) {
      const float d = disp.at<float>(y, x);
      truth.at<float>(y, x) =
          std::isfinite(d) ? float((d + calib.doffs) / (calib.baseline_mm / 1000.0 * calib.f)) : kNaN;
    }
  auto frame = gpu.frame(rig, images);
  MapperOptions opt;
  opt.pairs = "L2L+S";
  Mapper mapper(gpu.ctx, rig, opt);
  mapper.initialise(*frame, rest_poses(rig));
  const auto e = evaluate_depth(mapper.inverse_depth(0), truth, images[0]);
  test::diagf(
      "Middlebury motorcycle static stereo: accuracy@1/3/5%% %.3f/%.3f/%.3f, coverage %.3f, "
      "recall@3%% %.3f (%zu estimates)\n",
      e.accuracy[0], e.accuracy[2], e.accuracy[4], e.coverage, e.recall[2], e.estimates);
  for (const auto& t : mapper.stage_times())
    test::diagf("  %s %.1f ms\n", t.name.c_str(), t.gpu_ms);
  for (const auto& pr : mapper.last_pairs())
    test::diagf("  pair %u-%u: gain %.4f bias %.3f\n", pr.key_cam, pr.frame_cam, pr.gain, pr.bias);
  EXPECT_GE(e.accuracy[2], 0.85);
  EXPECT_GT(e.coverage, 0.2);
  // The two images differ in brightness (a real pair): with the pairs' brightness fitted
  // (mapper.fit_brightness, docs/decisions.md "Brightness of the search pairs") accuracy@3%
  // 0.936 and coverage 0.712, without it 0.917 and 0.675.
  EXPECT_GE(e.accuracy[2], 0.925);
  EXPECT_GT(e.coverage, 0.69);
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

TEST(DepthPropagation, TrueDepthOverFiveFrames) {
  Gpu gpu;
  const Scene scene = test_scene();
  const Rig rig = stereo_rig(160, 120, 150, 0.12);
  MapperOptions opt;
  opt.pairs = "intra";
  Mapper mapper(gpu.ctx, rig, opt);
  const Frames first = render_rig(scene, rig, Eigen::Isometry3d::Identity());
  std::vector<cv::Mat> var;
  for (const auto& d : first.idepth) var.push_back(cv::Mat(d.size(), CV_32F, cv::Scalar(1e-6)));
  mapper.set_depth(first.idepth, var);
  // The new keyframe is 5 frames on (4 cm right, 5 cm forward, 0.6 deg yaw per frame): the
  // occluder uncovers background on one side and hides it on the other.
  const int k = 5;
  Eigen::Isometry3d world_from_rig = Eigen::Isometry3d::Identity();
  world_from_rig.translation() = Eigen::Vector3d(0.04 * k, -0.01 * k, 0.05 * k);
  world_from_rig.linear() =
      Eigen::AngleAxisd(-0.01 * k, Eigen::Vector3d::UnitY()).toRotationMatrix();
  mapper.propagate(world_from_rig.inverse(), rest_poses(rig));
  const Frames last = render_rig(scene, rig, world_from_rig);
  for (int c = 0; c < 2; ++c) {
    const cv::Mat est = mapper.inverse_depth(c);
    size_t n = 0, good = 0, truth_known = 0, far_off = 0;
    for (int y = 0; y < est.rows; ++y)
      for (int x = 0; x < est.cols; ++x) {
        const float g = last.idepth[c].at<float>(y, x), d = est.at<float>(y, x);
        if (std::isfinite(g)) ++truth_known;
        if (!std::isfinite(d) || !std::isfinite(g)) continue;
        ++n;
        if (std::abs(g / d - 1.0) <= 0.01) ++good;
        if (std::abs(g / d - 1.0) > 0.1) ++far_off;  // a surviving occluded point
      }
    test::diagf(
        "propagation cam%d: %zu propagated (%.2f of the image), %.4f within 1%%, %zu off "
        "by > 10%%\n",
        c, n, double(n) / truth_known, double(good) / n, far_off);
    EXPECT_LE(far_off, n / 500);
    EXPECT_GT(n, truth_known / 2);
    EXPECT_GE(double(good) / n, 0.95);
  }
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

}  // namespace
}  // namespace flexvo

namespace flexvo {
namespace {

// paper-720p (reduced size): one keyframe, static stereo then the dynamic updates of the
// following frames, with true poses and either the true (flexed) rig or the rig at rest.
DepthEval run_synth_keyframe(const Dataset& data, bool true_rig, int frames) {
  Gpu gpu;
  const Rig& rig = data.rig();
  auto cam_from_rig = [&](size_t i) {
    std::vector<Eigen::Isometry3d> out;
    for (int c = 0; c < rig.num_cameras(); ++c)
      out.push_back(true_rig ? data.gt_cam_from_rig(i, c) : rig.cam_from_rig(c));
    return out;
  };
  MapperOptions opt;
  opt.pairs = "all+S";
  Mapper mapper(gpu.ctx, rig, opt);
  const auto key = data.frame(0);
  auto key_frame = gpu.frame(rig, key.images);
  mapper.initialise(*key_frame, cam_from_rig(0));
  for (int i = 1; i < frames; ++i) {
    auto f = gpu.frame(rig, data.frame(i).images);
    mapper.update(*f, data.gt_world_from_rig(i).inverse() * data.gt_world_from_rig(0),
                  cam_from_rig(i));
  }
  std::vector<DepthEval> evals;
  for (int c = 0; c < rig.num_cameras(); ++c)
    evals.push_back(evaluate_depth(mapper.inverse_depth(c), data.gt_inverse_depth(0, c),
                                   key.images[c]));
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
  return combine(evals);
}

TEST(DepthSynthetic, Paper720pTrueRigBeatsRigAtRest) {
  // The setting: paper-720p at its full 1280x720, one keyframe fused from its first
  // frames (7 here; a keyframe spans 5-10 frames in the pipeline) with true poses.
  const auto dir = test::temp_dir("depth_paper720p");
  synth::SynthOptions so;
  so.preset = "paper-720p";
  so.frames = 7;
  synth::write_sequence(so, dir);
  const auto data = open_dataset(dir);
  ASSERT_TRUE(data->has_gt_depth() && data->has_gt_cam_from_rig() && data->has_gt_poses());
  ASSERT_EQ(data->rig().cameras[0].width, 1280);
  if (test::diagnostics_enabled())
    for (int n = 1; n <= 7; ++n) {
      const auto e = run_synth_keyframe(*data, true, n);
      test::diagf("  %d frames: recall@3%% %.3f accuracy@3%% %.3f coverage %.3f\n", n, e.recall[2],
                  e.accuracy[2], e.coverage);
    }
  const DepthEval flex = run_synth_keyframe(*data, true, 7);
  const DepthEval rest = run_synth_keyframe(*data, false, 7);
  test::diagf(
      "paper-720p at 1280x720, 7 frames: recall@3%% true rig %.3f (accuracy@3%% %.3f, "
      "coverage %.3f), rig at rest %.3f (accuracy@3%% %.3f, coverage %.3f)\n",
      flex.recall[2], flex.accuracy[2], flex.coverage, rest.recall[2], rest.accuracy[2],
      rest.coverage);
  // The paper: 85.9% with the flexible model against 49.4% rigid (Fig. 1).
  EXPECT_GE(flex.recall[2], 0.85);
  EXPECT_GT(flex.recall[2], rest.recall[2] + 0.4);
}

}  // namespace
}  // namespace flexvo

namespace flexvo {
namespace {

TEST(DepthMapper, OptionsValidateNamesTheField) {
  auto message = [](const MapperOptions& o) { return test::error_of([&] { o.validate(); }); };
  MapperOptions opt;
  EXPECT_EQ(message(opt), "(no error)");
  opt.max_idepth = -1;
  EXPECT_NE(message(opt).find("max_idepth"), std::string::npos) << message(opt);
  opt = MapperOptions{};
  opt.fill_min = 100;
  EXPECT_THROW(opt.validate(), Error);
  // Each bad field alone gives its exact message.
  const std::pair<std::function<void(MapperOptions&)>, std::string> cases[] = {
      {[](MapperOptions& o) { o.init_half_window = 7; },
       "mapper option init_half_window: must be 2..6"},
      {[](MapperOptions& o) { o.coarse_min_px = 4; },
       "mapper option coarse_min_px: must be 0 (off) or >= 8"},
      {[](MapperOptions& o) { o.max_scale_change = 0.5; },
       "mapper option max_scale_change: must be >= 1"},
      {[](MapperOptions& o) { o.obs_correlation = NAN; },
       "mapper option obs_correlation: must be in [0, 1]"},
      {[](MapperOptions& o) { o.max_blacklist_new = -1; },
       "mapper option max_blacklist_new: must be >= 0"},
      {[](MapperOptions& o) { o.max_search_steps = 40000; },
       "mapper option max_search_steps: must be 3..32767, got 40000"},
      {[](MapperOptions& o) { o.select_rows = 65; },
       "mapper option select_rows: must be 0 (the device's choice) to 64, got 65"},
  };
  for (const auto& [set, want] : cases) {
    MapperOptions o;
    set(o);
    EXPECT_EQ(message(o), want);
  }
}

// The coarse pass of the search reads pyramid level 1: a frame without one is refused by name.
TEST(DepthMapper, RefusesFramesWithoutLevelOne) {
  Gpu gpu;
  const Rig rig = stereo_rig(64, 48, 60, 0.2);
  Mapper mapper(gpu.ctx, rig, MapperOptions{});
  const Frames f = render_rig(test_scene(), rig, Eigen::Isometry3d::Identity());
  auto one_level = gpu.frame(rig, f.images, 1);
  FLEXVO_EXPECT_ERROR(
      mapper.initialise(*one_level, rest_poses(rig)),
      "mapper: frame pyramids need at least 2 levels (the coarse search reads level 1)");
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

// The mapper's buffers hold the rig's image sizes: a frame of another size is refused, naming
// both, before anything is written beyond a camera's range.
TEST(DepthMapper, RefusesFramesOfAnotherSize) {
  Gpu gpu;
  const Rig rig = stereo_rig(64, 48, 60, 0.2);
  Mapper mapper(gpu.ctx, rig, MapperOptions{});
  const Rig other = stereo_rig(66, 48, 60, 0.2);
  const Frames f = render_rig(test_scene(), other, Eigen::Isometry3d::Identity());
  auto frame = gpu.frame(other, f.images);
  FLEXVO_EXPECT_ERROR(mapper.initialise(*frame, rest_poses(rig)),
                      "mapper: camera 0 of the frame is 66x48, the rig's 64x48");
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

TEST(DepthMapper, InitialisePropagateToNewKeyframe) {
  Gpu gpu;
  const Scene scene = test_scene();
  const Rig rig = stereo_rig(160, 120, 150, 0.2);
  MapperOptions opt;
  opt.pairs = "all+S";
  Mapper mapper(gpu.ctx, rig, opt);
  const Frames first = render_rig(scene, rig, Eigen::Isometry3d::Identity());
  auto f0 = gpu.frame(rig, first.images);
  mapper.initialise(*f0, rest_poses(rig));
  const auto e0 = evaluate_depth(mapper.inverse_depth(0), first.idepth[0], first.images[0]);
  const Eigen::Isometry3d world_from_rig = moved_rig();
  const Frames next = render_rig(scene, rig, world_from_rig);
  auto f1 = gpu.frame(rig, next.images);
  mapper.propagate_to(*f1, world_from_rig.inverse(), rest_poses(rig));
  const auto e1 = evaluate_depth(mapper.inverse_depth(0), next.idepth[0], next.images[0]);
  test::diagf(
      "initialise: accuracy@5%% %.3f coverage %.3f; new keyframe (propagated + static "
      "stereo): accuracy@5%% %.3f coverage %.3f\n",
      e0.accuracy[4], e0.coverage, e1.accuracy[4], e1.coverage);
  for (const auto& t : mapper.stage_times())
    test::diagf("  %s %.2f ms\n", t.name.c_str(), t.gpu_ms);
  EXPECT_GT(e0.accuracy[4], 0.8);
  EXPECT_GT(e1.accuracy[4], 0.8);
  EXPECT_GE(e1.coverage, 0.9 * e0.coverage);  // propagation keeps what static stereo found
  EXPECT_EQ(gpu.ctx.validation_message_count(), 0u);
}

}  // namespace
}  // namespace flexvo
