// Tracking with true depth on small in-process renders of the synthetic presets' scenes (the
// `flexvo synth` renderer, scaled-down images, few frames): rigid stereo accuracy, flexible
// stereo with stereo3 vs rigid, exposure steps with and without brightness estimation, and
// convergence from a perturbed start. Errors are frame-to-keyframe.
#include <gtest/gtest.h>

#include <optional>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "rigs/rig_model.h"
#include "rigs/se3.h"
#include "support/test_support.h"
#include "vo/frame.h"
#include "vo/synth/synth_motion.h"
#include "vo/synth/synth_render.h"
#include "vo/synth/synth_scene.h"
#include "vo/tracker.h"

namespace flexvo {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct SceneSpec {
  std::string name;
  int width, height;
  double hfov_deg, baseline_m;
  std::string flex_model;  // ground truth: "rigid", "stereo3", "free_rotation"
  double flex_deg, flex_deg_per_g;
  int frames;              // rendered frames 0..frames-1
  synth::PathSpec path;
  double fx_override = 0;  // kitti-like: fx of the scaled camera
  bool ladybug = false;    // six cameras as a Ladybug 3 in a room instead of street stereo
};

struct Sequence {
  Rig rig;
  std::string gt_model;
  std::vector<Eigen::Isometry3d> world_from_rig;
  std::vector<Eigen::VectorXd> theta;              // ground-truth rig parameters
  std::vector<std::vector<cv::Mat>> intensity;     // CV_32F per camera
  std::vector<std::vector<cv::Mat>> inv_depth;     // CV_32F per camera
};

Rig stereo_rig(const SceneSpec& s) {
  Rig rig;
  rig.rig_frame = "rig";
  for (int i = 0; i < 2; ++i) {
    CameraCalibration c;
    c.name = "cam" + std::to_string(i);
    c.width = s.width;
    c.height = s.height;
    c.fx = c.fy = s.fx_override > 0 ? s.fx_override
                                    : 0.5 * s.width / std::tan(0.5 * s.hfov_deg * kDeg);
    c.cx = 0.5 * (s.width - 1);
    c.cy = 0.5 * (s.height - 1);
    c.rig_from_cam.translation() = Eigen::Vector3d(i * s.baseline_m, 0, 0);
    rig.cameras.push_back(c);
  }
  return rig;
}

// As the ladybug6 preset: five cameras around the vertical axis 72 deg apart, one looking up.
Rig ladybug_rig(const SceneSpec& s) {
  Rig rig;
  rig.rig_frame = "rig";
  for (int i = 0; i < 6; ++i) {
    CameraCalibration c;
    c.name = "cam" + std::to_string(i);
    c.width = s.width;
    c.height = s.height;
    c.fx = c.fy = 0.5 * s.width / std::tan(0.5 * s.hfov_deg * kDeg);
    c.cx = 0.5 * (s.width - 1);
    c.cy = 0.5 * (s.height - 1);
    if (i < 5) {
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(-72.0 * i * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
      c.rig_from_cam.linear() = R;
      c.rig_from_cam.translation() = s.baseline_m * R.col(2);
    } else {
      c.rig_from_cam.linear() =
          Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
      c.rig_from_cam.translation() = Eigen::Vector3d(0, -0.05, 0);
    }
    rig.cameras.push_back(c);
  }
  return rig;
}

const Sequence& sequence(const SceneSpec& s) {
  static std::map<std::string, Sequence> cache;  // renders are shared by the tests of a binary
  auto it = cache.find(s.name);
  if (it != cache.end()) return it->second;
  Sequence seq;
  seq.rig = s.ladybug ? ladybug_rig(s) : stereo_rig(s);
  seq.gt_model = s.flex_model;
  const synth::Path path(s.path);
  const Eigen::Vector4d e = path.extent(s.frames);
  const synth::Scene scene =
      s.ladybug ? synth::make_room_scene(3, 6.0, 5.0, 3.2, path.footprint(300))
                : synth::make_street_scene(3, e[0] - 80, e[2] + 120, e[1] - 40, e[3] + 40);
  auto model = make_rig_model(s.flex_model, seq.rig);
  const synth::Flex flex({s.flex_model, s.flex_deg, s.flex_deg_per_g}, model->param_names(), 5);
  for (int k = 0; k < s.frames; ++k) {
    const Eigen::Isometry3d scene_from_rig = path.scene_from_rig(k);
    const Eigen::VectorXd theta = flex.theta(k / s.path.fps, path.rig_acceleration(k));
    seq.world_from_rig.push_back(scene_from_rig);
    seq.theta.push_back(theta);
    std::vector<cv::Mat> ims, depths;
    for (int c = 0; c < seq.rig.num_cameras(); ++c) {
      const auto& cal = seq.rig.cameras[c];
      synth::PinholeView view;
      view.width = cal.width;
      view.height = cal.height;
      view.fx = cal.fx;
      view.fy = cal.fy;
      view.cx = cal.cx;
      view.cy = cal.cy;
      view.world_from_cam = scene_from_rig * model->cam_from_rig(c, theta).inverse();
      cv::Mat im, d;
      synth::render_view(scene, view, im, d, 0);
      ims.push_back(im);
      depths.push_back(d);
    }
    seq.intensity.push_back(ims);
    seq.inv_depth.push_back(depths);
  }
  return cache.emplace(s.name, std::move(seq)).first->second;
}

// Stereo 1241x376 at half size (fx 718.9 / 2), 0.54 m baseline, rigid, 10 Hz city drive.
SceneSpec kitti_like() {
  return {"kitti-like", 620, 188, 0, 0.54, "rigid", 0, 0, 7,
          {synth::PathKind::kCityTurns, 10, 2.8, 0, 1.65}, 718.856 / 2};
}
// paper-720p at half size: 640x360, 90 deg, 0.4 m, symmetric stereo3 flex of 0.56 deg.
SceneSpec paper_720p() {
  return {"paper-720p", 640, 360, 90, 0.4, "stereo3", 0.56, 0.56, 9,
          {synth::PathKind::kStreetWeave, 30, 5.0, 0, 1.6}};
}

// paper-720p's drive with asymmetric flex: camera 1 turns freely (free_rotation, 0.56 deg).
SceneSpec asymmetric_flex() {
  SceneSpec s = paper_720p();
  s.name = "asymmetric-flex";
  s.flex_model = "free_rotation";
  s.frames = 7;
  return s;
}
// ladybug6 at half size: 192x256 per camera, rigid, room ellipse at 15 Hz.
SceneSpec ladybug6() {
  SceneSpec s{"ladybug6", 192, 256, 80, 0.06, "rigid", 0, 0, 6,
              {synth::PathKind::kRoomEllipse, 15, 0, 300, 1.4}};
  s.ladybug = true;
  return s;
}

cv::Mat to_u8(const cv::Mat& f, double gain = 1, double offset = 0) {
  cv::Mat out;
  f.convertTo(out, CV_8U, gain, offset);  // saturating, rounded
  return out;
}

struct Errors {
  std::vector<double> rot_deg, trans_mm;
  std::vector<Eigen::VectorXd> theta_err_deg;  // estimated - true
  std::vector<TrackResult> results;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}
double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? NAN : std::sqrt(s / v.size());
}

struct RunSpec {
  std::string model = "rigid";
  std::string pairs = "all";
  bool brightness = true;
  // Gain/offset applied to every frame after the keyframe, per camera.
  std::vector<Eigen::Vector2d> exposure;
  Eigen::Isometry3d start_offset = Eigen::Isometry3d::Identity();  // applied to the GT start
  bool start_from_truth = false;
  std::optional<RigPrior> prior;  // rig-parameter prior of every frame
  std::string depth_variance_weighting = "off";
  // Keyframe depth and its variance instead of the true depth (empty: true, variance 0).
  std::vector<cv::Mat> kf_depth, kf_var;
};

// Keyframe = frame 0 with true depth and true rig parameters (as the model can express them);
// frames 1.. tracked against it, each starting from the previous result.
Errors run(const Sequence& seq, const RunSpec& r, int first = 1, int last = -1) {
  auto& ctx = test::context();
  vk::ImageOps ops(ctx);
  vk::Stream stream(ctx);
  RigModelOptions paper;  // the paper's pan correction (eqs. 8-10), as these were measured
  paper.pan_lambda = 0.1;
  auto model = make_rig_model(r.model, seq.rig, paper);
  TrackerOptions opt;
  opt.tracking_pairs = r.pairs;
  opt.estimate_brightness = r.brightness;
  opt.levels = 4;
  opt.depth_variance_weighting = r.depth_variance_weighting;
  Tracker tracker(ctx, seq.rig, *model, opt);
  const int levels = 4;
  GpuFrame kf(ctx, ops, seq.rig, levels), fr(ctx, ops, seq.rig, levels);
  std::vector<cv::Mat> kf_images;
  for (const auto& im : seq.intensity[0]) kf_images.push_back(to_u8(im));
  kf.upload_and_record(stream, kf_images);
  stream.submit_and_wait();
  // Oracle keyframe rig parameters where the tracked model is the ground truth's.
  const Eigen::VectorXd theta_kf = r.model == seq.gt_model ? seq.theta[0] : model->rest_params();
  tracker.set_keyframe(kf, r.kf_depth.empty() ? seq.inv_depth[0] : r.kf_depth, theta_kf,
                       r.kf_var);
  Errors e;
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  Eigen::VectorXd theta = theta_kf;
  if (last < 0) last = static_cast<int>(seq.world_from_rig.size()) - 1;
  for (int f = first; f <= last; ++f) {
    std::vector<cv::Mat> ims;
    for (int c = 0; c < seq.rig.num_cameras(); ++c) {
      const Eigen::Vector2d x = r.exposure.empty() ? Eigen::Vector2d(1, 0) : r.exposure[c];
      ims.push_back(to_u8(seq.intensity[f][c], x(0), x(1)));
    }
    fr.upload_and_record(stream, ims);
    stream.submit_and_wait();
    const Eigen::Isometry3d truth = seq.world_from_rig[f].inverse() * seq.world_from_rig[0];
    if (r.start_from_truth) guess = r.start_offset * truth;
    const TrackResult res = tracker.track(fr, guess, theta, r.prior ? &*r.prior : nullptr);
    const Eigen::Isometry3d err = res.rigf_from_rigk * truth.inverse();
    e.rot_deg.push_back(Eigen::AngleAxisd(err.linear()).angle() / kDeg);
    e.trans_mm.push_back(err.translation().norm() * 1e3);
    if (r.model == seq.gt_model)
      e.theta_err_deg.push_back((res.theta_optimized - seq.theta[f]) / kDeg);
    e.results.push_back(res);
    guess = res.rigf_from_rigk;
    theta = res.theta;
  }
  EXPECT_EQ(ctx.validation_message_count(), 0u);
  return e;
}

void print(const char* what, const Errors& e) {
  test::diagf(
      "[ track ] %-34s median rot %.4f deg trans %.3f mm | rms rot %.4f deg trans %.3f mm"
      " | iters %d valid %.2f rms %.2f %s\n",
      what, median(e.rot_deg), median(e.trans_mm), rms(e.rot_deg), rms(e.trans_mm),
      e.results.back().iterations, e.results.back().valid_share, e.results.back().residual_rms,
      track_status_name(e.results.back().status));
}

TEST(TrackAccuracy, KittiLikeRigidStereo) {
  const Sequence& seq = sequence(kitti_like());
  for (const char* pairs : {"L2L", "all"}) {
    RunSpec r;
    r.pairs = pairs;
    const Errors e = run(seq, r);
    print((std::string("kitti-like rigid ") + pairs).c_str(), e);
    EXPECT_LE(median(e.rot_deg), 0.02);
    EXPECT_LE(median(e.trans_mm), 2.0);
    for (const auto& res : e.results) EXPECT_EQ(res.status, TrackStatus::kOk);
  }
}

TEST(TrackAccuracy, Paper720pFlexibleStereo3VsRigid) {
  const Sequence& seq = sequence(paper_720p());
  RunSpec flex;
  flex.model = "stereo3";
  const Errors ef = run(seq, flex);
  RunSpec rigid;
  rigid.model = "rigid";
  const Errors er = run(seq, rigid);
  print("paper-720p stereo3 all", ef);
  print("paper-720p rigid all", er);
  std::vector<double> roll, pan, tilt;
  for (const auto& t : ef.theta_err_deg) {
    roll.push_back(t(0));
    pan.push_back(t(1));
    tilt.push_back(t(2));
  }
  double flex_max = 0;
  for (const auto& t : seq.theta) flex_max = std::max(flex_max, t.cwiseAbs().maxCoeff() / kDeg);
  test::diagf(
      "[ track ] paper-720p stereo3 rig parameter rms error: roll %.4f pan %.4f tilt %.4f "
      "deg (true flex up to %.3f deg)\n",
      rms(roll), rms(pan), rms(tilt), flex_max);
  EXPECT_LE(rms(roll), 0.02);
  EXPECT_LE(rms(tilt), 0.02);
  EXPECT_LE(rms(pan), 0.05);
  // Rig pose error: rigid at least 3x worse (rotation and translation RMS).
  test::diagf("[ track ] paper-720p rigid / stereo3 pose error ratio: rot %.1fx trans %.1fx\n",
              rms(er.rot_deg) / rms(ef.rot_deg), rms(er.trans_mm) / rms(ef.trans_mm));
  EXPECT_GE(rms(er.rot_deg), 3.0 * rms(ef.rot_deg));
  EXPECT_GE(rms(er.trans_mm), 3.0 * rms(ef.trans_mm));
}

// Camera 0 to camera 0 alone cannot see stereo3's parameters (each turns camera 0 about its
// centre, which the rig motion absorbs): with a prior they stay at its mean, and the rig pose
// is as accurate as with the rigid model; the posterior sigma stays the prior's.
TEST(TrackAccuracy, RigParametersThePairsCannotSeeStayAtTheirPrior) {
  const Sequence& seq = sequence(paper_720p());
  RunSpec l2l;
  l2l.model = "stereo3";
  l2l.pairs = "L2L";
  RigPrior prior;
  prior.mean = seq.theta[0];
  prior.information = Eigen::Matrix3d::Identity() / (kDeg * kDeg);  // sigma 1 deg
  l2l.prior = prior;
  const Errors e = run(seq, l2l, 1, 4);
  print("paper-720p stereo3 L2L with prior", e);
  RunSpec free = l2l;
  free.prior.reset();
  const Errors ef = run(seq, free, 1, 4);
  for (size_t i = 0; i < e.results.size(); ++i)
    test::diagf("[ track ] L2L frame %zu: |theta - prior mean| %.4f deg with prior, %.4f without\n",
                i + 1, (e.results[i].theta_optimized - prior.mean).cwiseAbs().maxCoeff() / kDeg,
                (ef.results[i].theta_optimized - prior.mean).cwiseAbs().maxCoeff() / kDeg);
  for (const auto& res : e.results) {
    // Not exactly 0: the float reductions leave the flat direction of H slightly curved.
    EXPECT_LE((res.theta_optimized - prior.mean).cwiseAbs().maxCoeff() / kDeg, 0.05);
    ASSERT_EQ(res.theta_covariance.rows(), 3);
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(std::sqrt(res.theta_covariance(i, i)) / kDeg, 1.0, 0.05) << "parameter " << i;
    EXPECT_EQ(res.status, TrackStatus::kOk);
  }
  // With all pairs the images determine the parameters: the posterior is far tighter.
  RunSpec all = l2l;
  all.pairs = "all";
  const Errors ea = run(seq, all, 1, 4);
  for (const auto& res : ea.results)
    for (int i = 0; i < 3; ++i) EXPECT_LT(std::sqrt(res.theta_covariance(i, i)) / kDeg, 0.05);
}

// Depth-variance weighting (docs/decisions.md): a keyframe whose inverse depth is 0.02 1/m too
// large over the right half of both cameras (an offset, which is what a toe-in does to static
// stereo), with a variance that says so (sigma 0.02 1/m), and exact elsewhere (sigma 0.0005).
// Unweighted, the cross-camera pairs re-measure the wrong depth as a pan and pull pan off;
// weighted ("cross"), those points count for less and pan stays nearer the truth.
TEST(TrackAccuracy, UncertainWrongDepthPullsPanLessWhenWeighted) {
  const Sequence& seq = sequence(paper_720p());
  std::vector<cv::Mat> depth, var;
  for (int c = 0; c < 2; ++c) {
    cv::Mat d = seq.inv_depth[0][c].clone(), v(d.size(), CV_32F);
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x < d.cols; ++x) {
        const bool wrong = x > d.cols / 2;
        const float s = wrong ? 0.02f : 0.0005f;  // 1/m
        if (wrong) d.at<float>(y, x) += 0.02f;
        v.at<float>(y, x) = s * s;
      }
    depth.push_back(d);
    var.push_back(v);
  }
  auto pan_rms = [&](const Errors& e) {
    std::vector<double> pan;
    for (const auto& t : e.theta_err_deg) pan.push_back(t(1));
    return rms(pan);
  };
  RunSpec r;  // RunSpec's weighting is off
  r.model = "stereo3";
  const Errors truth = run(seq, r);
  r.kf_depth = depth;
  r.kf_var = var;
  const Errors off = run(seq, r);
  print("paper-720p stereo3, wrong depth, off", off);
  r.depth_variance_weighting = "cross";
  const Errors cross = run(seq, r);
  print("paper-720p stereo3, wrong depth, cross", cross);
  test::diagf(
      "[ track ] paper-720p stereo3 pan rms error: true depth %.4f deg; half the depth off by "
      "0.02 1/m: unweighted %.4f, weighted (cross) %.4f deg\n",
      pan_rms(truth), pan_rms(off), pan_rms(cross));
  // Measured: 0.0279 unweighted, 0.0055 weighted (0.0019 with the true depth). The rig
  // rotation gains too (0.039 -> 0.025 deg); translation does not: the same-camera pairs,
  // unweighted, see the wrong depth as a wrong scale either way.
  EXPECT_LT(pan_rms(cross), 0.5 * pan_rms(off));
  EXPECT_LT(rms(cross.rot_deg), rms(off.rot_deg));
}

TEST(TrackAccuracy, AsymmetricFlexFreeRotationRecoversEachCamera) {
  const Sequence& seq = sequence(asymmetric_flex());
  RunSpec free;
  free.model = "free_rotation";
  const Errors ef = run(seq, free);
  RunSpec sym;
  sym.model = "stereo3";
  const Errors es = run(seq, sym);
  RunSpec rigid;
  const Errors er = run(seq, rigid);
  print("asymmetric flex, free_rotation all", ef);
  print("asymmetric flex, stereo3 all (reported)", es);
  print("asymmetric flex, rigid all (reported)", er);
  std::vector<double> comp[3];
  for (const auto& t : ef.theta_err_deg)
    for (int i = 0; i < 3; ++i) comp[i].push_back(t(i));
  test::diagf("[ track ] free_rotation cam1 rotation rms error: rx %.4f ry %.4f rz %.4f deg\n",
              rms(comp[0]), rms(comp[1]), rms(comp[2]));
  for (int i = 0; i < 3; ++i) EXPECT_LE(rms(comp[i]), 0.03) << "component " << i;
  EXPECT_LE(median(ef.rot_deg), 0.02);
  EXPECT_LE(median(ef.trans_mm), 3.0);
}

TEST(TrackAccuracy, Ladybug6IntraBeatsCameraZeroAlone) {
  const Sequence& seq = sequence(ladybug6());
  RunSpec intra;
  intra.pairs = "intra";
  const Errors ei = run(seq, intra);
  RunSpec l2l;
  l2l.pairs = "L2L";
  const Errors el = run(seq, l2l);
  print("ladybug6 intra", ei);
  print("ladybug6 L2L (camera 0 alone)", el);
  EXPECT_LT(rms(ei.rot_deg), rms(el.rot_deg));
  EXPECT_LT(rms(ei.trans_mm), rms(el.trans_mm));
}

TEST(TrackAccuracy, ExposureStepWithBrightnessEstimation) {
  const Sequence& seq = sequence(kitti_like());
  RunSpec base;
  const Errors e0 = run(seq, base);
  RunSpec step;
  // Steps that keep most pixels unsaturated (a clipped pixel breaks the affine model).
  step.exposure = {Eigen::Vector2d(0.85, 12.0), Eigen::Vector2d(1.1, -18.0)};
  const Errors e1 = run(seq, step);
  RunSpec off = step;
  off.brightness = false;
  const Errors e2 = run(seq, off);
  print("kitti-like no exposure change", e0);
  print("kitti-like exposure step, estimated", e1);
  print("kitti-like exposure step, not estimated", e2);
  const double r0 = rms(e0.rot_deg), t0 = rms(e0.trans_mm);
  EXPECT_LE(rms(e1.rot_deg), 1.5 * std::max(r0, 0.002));
  EXPECT_LE(rms(e1.trans_mm), 1.5 * std::max(t0, 0.2));
  // Without brightness estimation the same step hurts clearly.
  EXPECT_GT(std::max(rms(e2.rot_deg) / r0, rms(e2.trans_mm) / t0), 2.0);
  // Recovered (a, b) of pair 0-0 is the step of camera 0 (keyframe unchanged).
  const Eigen::Vector2d ab = e1.results.back().brightness[0];
  test::diagf("[ track ] pair 0-0 brightness estimate a %.4f b %.3f (true 0.85, 12)\n", ab(0),
              ab(1));
  // The gain comes out a few percent low: bilinear sampling at sub-pixel positions flattens the
  // high-gradient points' contrast in the frame (not in the keyframe); b compensates, so the
  // mapping at mid grey is right.
  EXPECT_NEAR(ab(0), 0.85, 0.05);
  EXPECT_NEAR(ab(0) * 128 + ab(1), 0.85 * 128 + 12, 2.5);
}

TEST(TrackAccuracy, ConvergesFrom5cmAnd2DegOff) {
  const Sequence& seq = sequence(kitti_like());
  RunSpec truth;
  truth.start_from_truth = true;
  const Errors ref = run(seq, truth, 3, 3);
  RunSpec off = truth;
  Vec6 xi;
  xi.head<3>() = Eigen::Vector3d(0.03, -0.03, 0.025).normalized() * 0.05;
  xi.tail<3>() = Eigen::Vector3d(0.5, 1.0, -0.3).normalized() * 2.0 * kDeg;
  off.start_offset = se3_exp(xi);
  const Errors e = run(seq, off, 3, 3);
  print("kitti-like frame 3 from truth", ref);
  print("kitti-like frame 3 from 5 cm / 2 deg off", e);
  const Eigen::Isometry3d d =
      e.results[0].rigf_from_rigk * ref.results[0].rigf_from_rigk.inverse();
  EXPECT_LE(Eigen::AngleAxisd(d.linear()).angle() / kDeg, 0.005);
  EXPECT_LE(d.translation().norm() * 1e3, 0.5);
  EXPECT_LE(e.rot_deg[0], 0.02);
  EXPECT_LE(e.trans_mm[0], 2.0);
}

}  // namespace
}  // namespace flexvo
