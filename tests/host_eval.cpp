// Trajectory evaluation (vo/eval/eval.h): alignment, ATE, RPE, KITTI segment errors, drift,
// loop gap and rig parameter errors on trajectories whose true figures are known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "runtime/error.h"
#include "support/test_support.h"
#include "vo/eval/eval.h"

namespace flexvo {
namespace {

Eigen::Isometry3d make_pose(const Eigen::Vector3d& t, const Eigen::Matrix3d& r) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = r;
  T.translation() = t;
  return T;
}

Eigen::Matrix3d rot_z_deg(double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Poses by composing the same body-frame step n - 1 times from the identity.
std::vector<Eigen::Isometry3d> compose_steps(size_t n, const Eigen::Isometry3d& step) {
  std::vector<Eigen::Isometry3d> poses{Eigen::Isometry3d::Identity()};
  while (poses.size() < n) poses.push_back(poses.back() * step);
  return poses;
}

AssociatedPoses pair_up(const std::vector<Eigen::Isometry3d>& gt,
                        const std::vector<Eigen::Isometry3d>& est) {
  AssociatedPoses a;
  a.gt = gt;
  a.est = est;
  a.gt_count = gt.size();
  a.est_count = est.size();
  for (size_t i = 0; i < gt.size(); ++i) a.timestamps_ns.push_back(static_cast<int64_t>(i) * 100);
  return a;
}

EvalOptions with_alignment(Alignment alignment) {
  EvalOptions o;
  o.alignment = alignment;
  return o;
}

// A wiggly 3-D trajectory (not planar, so every alignment is unique).
std::vector<Eigen::Isometry3d> wiggly(size_t n) {
  std::vector<Eigen::Isometry3d> poses;
  for (size_t i = 0; i < n; ++i) {
    const double s = 0.05 * static_cast<double>(i);
    poses.push_back(make_pose(Eigen::Vector3d(3 * std::sin(s), 0.5 * std::sin(2.3 * s), s),
                              rot_z_deg(10 * std::sin(s))));
  }
  return poses;
}

TEST(EvalAlign, UmeyamaRecoversKnownSe3AndSim3) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5, 5);
  std::vector<Eigen::Vector3d> est;
  for (int i = 0; i < 50; ++i) est.emplace_back(u(rng), u(rng), u(rng));
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(1.5, -3, 12);
  for (double scale : {1.0, 2.5, 0.3}) {
    std::vector<Eigen::Vector3d> gt;
    for (const auto& p : est) gt.push_back(scale * r * p + t);
    const Alignment kind = scale == 1.0 ? Alignment::kSe3 : Alignment::kSim3;
    const Similarity3 s = umeyama_alignment(est, gt, kind);
    EXPECT_NEAR((s.rotation - r).norm(), 0, 1e-12) << "scale " << scale;
    EXPECT_NEAR((s.translation - t).norm(), 0, 1e-11) << "scale " << scale;
    EXPECT_NEAR(s.scale, scale, 1e-12);
  }
  // SE(3) never rescales, none is the identity.
  std::vector<Eigen::Vector3d> gt2;
  for (const auto& p : est) gt2.push_back(2.0 * p);
  EXPECT_DOUBLE_EQ(umeyama_alignment(est, gt2, Alignment::kSe3).scale, 1.0);
  const Similarity3 none = umeyama_alignment(est, gt2, Alignment::kNone);
  EXPECT_TRUE(none.rotation.isIdentity(0));
  EXPECT_TRUE(none.translation.isZero(0));
  EXPECT_THROW(umeyama_alignment(est, {}, Alignment::kSe3), Error);
}

TEST(EvalAte, PerturbedTrajectoryGivesTheNoiseLevel) {
  const auto gt = wiggly(4000);
  std::mt19937 rng(3);
  const double sigma = 0.02;  // per axis: expected RMSE sigma * sqrt(3)
  std::normal_distribution<double> noise(0, sigma);
  // The estimate lives in another world frame: ATE must not depend on it after alignment.
  const Eigen::Isometry3d other_from_world =
      make_pose(Eigen::Vector3d(10, -4, 2), Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, 0).normalized()).toRotationMatrix());
  std::vector<Eigen::Isometry3d> est;
  for (const auto& p : gt) {
    Eigen::Isometry3d q = p;
    q.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    est.push_back(other_from_world * q);
  }
  const TrajectoryEval ev = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kSe3));
  EXPECT_NEAR(ev.ate_m.rmse, sigma * std::sqrt(3.0), 0.03 * sigma * std::sqrt(3.0));
  EXPECT_EQ(ev.ate_m.count, gt.size());
  EXPECT_EQ(ev.ate_errors_m.size(), gt.size());
  // Without alignment the world offset dominates.
  const TrajectoryEval raw = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kNone));
  EXPECT_GT(raw.ate_m.rmse, 5.0);
}

TEST(EvalAte, Sim3RemovesScaleAndScalesRelativeMotion) {
  const auto gt = wiggly(500);
  std::vector<Eigen::Isometry3d> est;
  const Eigen::Matrix3d r = rot_z_deg(40);
  for (const auto& p : gt) {
    // A monocular estimate: world rotated, shifted and at 0.4 of the true scale.
    est.push_back(make_pose(0.4 * (r * p.translation()) + Eigen::Vector3d(1, 2, 3), r * p.linear()));
  }
  const TrajectoryEval sim = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kSim3));
  EXPECT_NEAR(sim.gt_from_est.scale, 2.5, 1e-9);
  EXPECT_LT(sim.ate_m.rmse, 1e-9);
  EXPECT_LT(sim.rpe_frame.translation_m.rmse, 1e-9);
  EXPECT_LT(sim.rpe_frame.rotation_deg.rmse, 1e-6);
  EXPECT_LT(sim.kitti.t_err_percent, 1e-6);
  EXPECT_LT(sim.drift_percent, 1e-6);
  const TrajectoryEval se3 = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kSe3));
  EXPECT_GT(se3.ate_m.rmse, 0.1);
  EXPECT_GT(se3.kitti.t_err_percent, 20.0);  // 0.4 of the true motion
}

TEST(EvalRpe, HandMadeTrajectories) {
  const Eigen::Isometry3d step_gt = make_pose(Eigen::Vector3d(1, 0, 0), Eigen::Matrix3d::Identity());
  const auto gt = compose_steps(101, step_gt);  // 100 m straight ahead, 1 m per frame

  // 1 degree too much yaw each frame, translation per frame right: 0 m, 1 deg per pair.
  const auto yaw = compose_steps(101, make_pose(Eigen::Vector3d(1, 0, 0), rot_z_deg(1)));
  RpeResult r = relative_pose_error(gt, yaw, 0.0);
  EXPECT_EQ(r.translation_m.count, 100u);
  EXPECT_NEAR(r.translation_m.rmse, 0, 1e-12);
  EXPECT_NEAR(r.rotation_deg.rmse, 1.0, 1e-9);
  EXPECT_NEAR(r.rotation_deg.max, 1.0, 1e-9);

  // 1.1 m per frame: 0.1 m per frame, 0.5 m over 5 m.
  const auto fast = compose_steps(101, make_pose(Eigen::Vector3d(1.1, 0, 0), Eigen::Matrix3d::Identity()));
  r = relative_pose_error(gt, fast, 0.0);
  EXPECT_NEAR(r.translation_m.rmse, 0.1, 1e-9);
  EXPECT_NEAR(r.rotation_deg.rmse, 0, 1e-9);
  r = relative_pose_error(gt, fast, 5.0);
  EXPECT_EQ(r.translation_m.count, 96u);  // starts 0..95 reach 5 m
  EXPECT_NEAR(r.translation_m.rmse, 0.5, 1e-9);
  // With the scale correction of a Sim(3) fit the same estimate is perfect.
  r = relative_pose_error(gt, fast, 5.0, 1.0 / 1.1);
  EXPECT_NEAR(r.translation_m.rmse, 0, 1e-9);

  // Alternating sideways error of +-0.2 m: every frame-to-frame motion is off by 0.4 m.
  std::vector<Eigen::Isometry3d> zigzag = gt;
  for (size_t i = 0; i < zigzag.size(); ++i) zigzag[i].translation().y() += i % 2 ? 0.2 : -0.2;
  r = relative_pose_error(gt, zigzag, 0.0);
  EXPECT_NEAR(r.translation_m.rmse, 0.4, 1e-9);
  EXPECT_NEAR(r.translation_m.mean, 0.4, 1e-9);
}

TEST(EvalKitti, SegmentLengthRule) {
  EXPECT_EQ(kitti_segment_lengths(1000), (std::vector<double>{100, 200, 300, 400, 500, 600, 700, 800}));
  const auto short_lengths = kitti_segment_lengths(59.9);  // the shared KITTI excerpt
  ASSERT_EQ(short_lengths.size(), 8u);
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(short_lengths[k], 5.0 * (k + 1), 1e-12);
  EXPECT_NEAR(kitti_segment_lengths(500)[0], 50, 1e-12);
  EXPECT_NEAR(kitti_segment_lengths(1.0)[0], 0.1, 1e-12);
  EXPECT_TRUE(kitti_segment_lengths(0.0).empty());
}

TEST(EvalKitti, OnePercentScaleDriftGivesOnePercent) {
  // 1000 m straight at 0.5 m per frame, the estimate 1% long: every segment is 1% off.
  const auto gt = compose_steps(2001, make_pose(Eigen::Vector3d(0, 0, 0.5), Eigen::Matrix3d::Identity()));
  const auto est = compose_steps(2001, make_pose(Eigen::Vector3d(0, 0, 0.505), Eigen::Matrix3d::Identity()));
  const TrajectoryEval ev = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kNone));
  ASSERT_EQ(ev.kitti.per_length.size(), 8u);
  EXPECT_EQ(ev.kitti.step_frames, 10);
  EXPECT_NEAR(ev.kitti.per_length[0].length_m, 100, 1e-12);
  // The devkit's segment ends one frame past the length: 1% of (len + 0.5 m) over len.
  EXPECT_NEAR(ev.kitti.t_err_percent, 1.0, 0.01);
  EXPECT_NEAR(ev.kitti.r_err_deg_per_m, 0, 1e-9);
  for (const auto& seg : ev.kitti.per_length) EXPECT_NEAR(seg.t_err_percent, 1.0, 0.006);
  EXPECT_NEAR(ev.drift_percent, 1.0, 1e-9);
  EXPECT_FALSE(ev.is_loop);
  EXPECT_FALSE(ev.loop_gap_percent.has_value());
}

TEST(EvalKitti, RotationDriftRate) {
  // 0.02 deg of extra yaw per metre, on a 60 m path: segment lengths 5..40 m from the rule.
  const double rate = 0.02;
  const auto gt = compose_steps(601, make_pose(Eigen::Vector3d(0.1, 0, 0), Eigen::Matrix3d::Identity()));
  const auto est = compose_steps(601, make_pose(Eigen::Vector3d(0.1, 0, 0), rot_z_deg(rate * 0.1)));
  const TrajectoryEval ev = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kNone));
  ASSERT_FALSE(ev.kitti.per_length.empty());
  EXPECT_NEAR(ev.kitti.per_length[0].length_m, 5, 1e-12);
  EXPECT_EQ(ev.kitti.step_frames, 10);  // 601 frames: the devkit's step
  // Segment of len + 0.1 m turned by rate * (len + 0.1) over len.
  EXPECT_NEAR(ev.kitti.r_err_deg_per_m, rate, 0.03 * rate);
}

TEST(EvalLoop, CircleGapAndDrift) {
  // GT: a full circle of radius 10 m in 360 steps (ends where it starts).
  std::vector<Eigen::Isometry3d> gt, est;
  const size_t n = 361;
  for (size_t i = 0; i < n; ++i) {
    const double a = 2 * M_PI * static_cast<double>(i) / (n - 1);
    gt.push_back(make_pose(Eigen::Vector3d(10 * std::cos(a), 0, 10 * std::sin(a)),
                           Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()).toRotationMatrix()));
    Eigen::Isometry3d e = gt.back();
    e.translation() += Eigen::Vector3d(0.5, 0, 0) * static_cast<double>(i) / (n - 1);
    est.push_back(e);
  }
  const TrajectoryEval ev = evaluate_trajectory(pair_up(gt, est), with_alignment(Alignment::kNone));
  const double path = path_distances(gt).back();
  EXPECT_NEAR(path, 2 * M_PI * 10, 0.01);
  EXPECT_NEAR(ev.path_length_m, path, 1e-12);
  ASSERT_TRUE(ev.is_loop);
  ASSERT_TRUE(ev.loop_gap_percent.has_value());
  EXPECT_NEAR(*ev.loop_gap_percent, 100 * 0.5 / path, 1e-9);
  // The first poses agree, so drift is the end-point miss of 0.5 m as well.
  EXPECT_NEAR(ev.drift_percent, 100 * 0.5 / path, 1e-9);
  // Half a circle does not return to its start.
  const std::vector<Eigen::Isometry3d> half_gt(gt.begin(), gt.begin() + 181),
      half_est(est.begin(), est.begin() + 181);
  EXPECT_FALSE(evaluate_trajectory(pair_up(half_gt, half_est)).loop_gap_percent.has_value());
}

TEST(EvalAssociate, ByTimeWithToleranceAndByIndex) {
  std::vector<StampedPose> gt, est;
  for (int i = 0; i < 20; ++i) {
    gt.push_back({i * 100'000'000LL, make_pose(Eigen::Vector3d(i, 0, 0), Eigen::Matrix3d::Identity())});
    if (i % 2 == 0)  // every other frame, 3 ms late
      est.push_back({i * 100'000'000LL + 3'000'000, gt.back().pose});
  }
  const AssociatedPoses a = associate_by_time(gt, est, 5'000'000, "gt.txt", "est.txt");
  EXPECT_EQ(a.gt.size(), 10u);
  EXPECT_EQ(a.gt_count, 20u);
  EXPECT_EQ(a.est_count, 10u);
  for (size_t i = 0; i < a.gt.size(); ++i)
    EXPECT_TRUE(a.gt[i].translation().isApprox(a.est[i].translation())) << i;
  EXPECT_TRUE(test::error_contains(
      [&] { associate_by_time(gt, est, 2'000'000, "gt.txt", "est.txt"); }, {"est.txt", "gt.txt"}));
  EXPECT_TRUE(test::error_contains([&] { associate_by_index(gt, est, "gt.txt", "est.txt"); },
                                   {"10 poses", "has 20"}));
  EXPECT_EQ(associate_by_index(gt, gt, "a", "b").gt.size(), 20u);
}

TEST(EvalRigParams, RmsePerParameterAndRestAssumption) {
  ParamTable gt{{"roll", "pan", "tilt"}, {}, {}};
  ParamTable est{{"pan", "roll"}, {}, {}};
  for (int i = 0; i < 10; ++i) {
    gt.timestamps_ns.push_back(i * 50'000'000LL);
    gt.rows.push_back({0.5 * i, 1.0, i % 2 ? 0.3 : -0.3});
    est.timestamps_ns.push_back(i * 50'000'000LL + 1'000'000);
    est.rows.push_back({1.0 + (i % 2 ? 0.2 : -0.2), 0.5 * i + 0.1});
  }
  const ParamEval ev = evaluate_rig_params(est, gt, 5'000'000);
  EXPECT_EQ(ev.frames, 10u);
  ASSERT_EQ(ev.rmse_deg.size(), 3u);
  EXPECT_NEAR(ev.rmse_deg.at("roll"), 0.1, 1e-12);
  EXPECT_NEAR(ev.rmse_deg.at("pan"), 0.2, 1e-12);
  EXPECT_NEAR(ev.rmse_deg.at("tilt"), 0.3, 1e-12);  // not estimated: against the rest value 0
  EXPECT_EQ(ev.assumed_rest, std::vector<std::string>{"tilt"});
  EXPECT_THROW(evaluate_rig_params(est, gt, 500'000), Error);

  // CSV round trip.
  const auto dir = test::temp_dir("vo_eval_params");
  write_param_table(dir / "p.csv", gt);
  const ParamTable back = read_param_table(dir / "p.csv");
  EXPECT_EQ(back.names, gt.names);
  EXPECT_EQ(back.timestamps_ns, gt.timestamps_ns);
  ASSERT_EQ(back.rows.size(), gt.rows.size());
  for (size_t i = 0; i < gt.rows.size(); ++i)
    for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(back.rows[i][k], gt.rows[i][k], 1e-9);
}

// The cameras' rotation against camera 0, compared across models: stereo3's pan p turns the
// cameras by +-p/2 about y, free_rotation's cam1_ry = -p turns camera 1 alone by p the other
// way; between the two cameras the same rotation (KITTI's layout, camera 1 at +x). A rigid run
// against free_rotation truth scores the truth's whole turn.
TEST(EvalRigParams, RelativeRotationsCompareAcrossModels) {
  const Rig rig = test::parallel_stereo_rig(640, 360, 500, 0.54);
  ParamTable gt, s3, rigid, odd;
  gt.names = {"cam1_rx", "cam1_ry", "cam1_rz"};
  s3.names = {"roll", "pan", "tilt"};
  odd.names = {"bend"};
  for (int i = 0; i < 6; ++i) {
    const int64_t t = i * 100'000'000LL;
    const double p = 0.1 * i;  // deg
    gt.timestamps_ns.push_back(t);
    gt.rows.push_back({0.0, -p, 0.0});
    s3.timestamps_ns.push_back(t);
    s3.rows.push_back({0.0, p, 0.0});
    rigid.timestamps_ns.push_back(t);
    rigid.rows.push_back({});
    odd.timestamps_ns.push_back(t);
    odd.rows.push_back({1.0});
  }
  const RelativeRotationEval same = evaluate_relative_rotations(s3, gt, "free_rotation", rig, 1000);
  EXPECT_EQ(same.est_model, "stereo3");
  EXPECT_EQ(same.frames, 6u);
  ASSERT_EQ(same.rmse_deg.size(), 1u);
  EXPECT_NEAR(same.rmse_deg.at(rig.cameras[1].name), 0.0, 1e-9);
  const RelativeRotationEval rest =
      evaluate_relative_rotations(rigid, gt, "free_rotation", rig, 1000);
  EXPECT_EQ(rest.est_model, "rigid");
  double sq = 0;
  for (int i = 0; i < 6; ++i) sq += 0.01 * i * i;
  EXPECT_NEAR(rest.rmse_deg.at(rig.cameras[1].name), std::sqrt(sq / 6), 1e-9);
  // The pan of the wrong sign: twice the turn.
  for (auto& row : s3.rows) row[1] = -row[1];
  EXPECT_NEAR(evaluate_relative_rotations(s3, gt, "free_rotation", rig, 1000)
                  .rmse_deg.at(rig.cameras[1].name),
              2 * std::sqrt(sq / 6), 1e-9);
  const RelativeRotationEval none =
      evaluate_relative_rotations(odd, gt, "free_rotation", rig, 1000);
  EXPECT_TRUE(none.est_model.empty());
  EXPECT_TRUE(none.rmse_deg.empty());
}

TEST(EvalRigParams, BadTablesNameFileAndField) {
  const auto dir = test::temp_dir("vo_eval_params_bad");
  auto expect_error = [&](const std::string& name, const std::string& text,
                          const std::string& needle) {
    {
      std::ofstream(dir / name) << text;
    }
    EXPECT_TRUE(test::error_contains([&] { read_param_table(dir / name); }, {name, needle}))
        << name;
  };
  expect_error("header.csv", "time,roll\n0.0,1\n", "expected the header");
  expect_error("count.csv", "timestamp,roll,pan\n0.0,1\n", "found 2");
  expect_error("number.csv", "timestamp,roll\n0.0,abc\n", "column roll");
  expect_error("order.csv", "timestamp,roll\n0.2,1\n0.1,1\n", "backwards");
  expect_error("missing_file.csv", "", "empty");
  EXPECT_THROW(read_param_table(dir / "does_not_exist.csv"), Error);
}

}  // namespace
}  // namespace flexvo
