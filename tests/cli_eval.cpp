// `flexvo eval --gt --est` end to end on trajectories written here with known errors, and bad
// input (missing file, corrupt line, mismatched lengths, unknown options) naming the culprit.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "rigs/rig_model.h"
#include "support/test_support.h"
#include "vo/eval/eval.h"
#include "vo/frame.h"
#include "vo/io/dataset.h"
#include "vo/io/pfm.h"
#include "vo/io/trajectory_io.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

using test::cli;

// A closed loop in the x-z plane (camera-style: y down), radius 5 m, 200 frames at 10 Hz.
std::vector<StampedPose> loop_trajectory() {
  std::vector<StampedPose> poses;
  const int n = 201;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / (n - 1);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(5 * std::cos(a), 0.3 * std::sin(3 * a), 5 * std::sin(a));
    poses.push_back({1'000'000'000LL + i * 100'000'000LL, T});
  }
  return poses;
}

// The same trajectory in another world frame, positions off by +-`offset` along the world y
// axis (alternating, so no rigid motion can remove it).
std::vector<StampedPose> moved_with_offset(const std::vector<StampedPose>& gt, double offset,
                                           double scale = 1.0) {
  Eigen::Isometry3d other_from_world = Eigen::Isometry3d::Identity();
  other_from_world.linear() =
      Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
  other_from_world.translation() = Eigen::Vector3d(3, -1, 7);
  std::vector<StampedPose> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    Eigen::Isometry3d T = gt[i].pose;
    T.translation().y() += i % 2 ? offset : -offset;
    T = other_from_world * T;
    T.translation() *= scale;
    est.push_back({gt[i].timestamp_ns, T});
  }
  return est;
}

std::vector<Eigen::Isometry3d> poses_only(const std::vector<StampedPose>& p) {
  std::vector<Eigen::Isometry3d> out;
  for (const auto& s : p) out.push_back(s.pose);
  return out;
}

// paper-720p at 160x90 (`frames` frames, `extra` synth flags) written to `out`; false (and a
// failure naming the output) when flexvo synth fails.
bool render_small(const fs::path& out, int frames, const std::string& extra = "") {
  std::string text;
  const int rc = test::run_command(cli() + " synth --preset paper-720p --frames " +
                                       std::to_string(frames) + " --size 160x90 --quiet " + extra +
                                       "--out " + out.string(),
                                   &text);
  EXPECT_EQ(rc, 0) << text;
  return rc == 0;
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST(CliEval, TumFilesGiveKnownFigures) {
  const auto dir = test::temp_dir("cli_eval_tum");
  const auto gt = loop_trajectory();
  write_tum_trajectory(dir / "gt.txt", gt);
  write_tum_trajectory(dir / "est.txt", moved_with_offset(gt, 0.05));
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " eval --gt " + (dir / "gt.txt").string() + " --est " +
                                  (dir / "est.txt").string() + " --format tum --json " +
                                  (dir / "e.json").string(),
                              &out),
            0)
      << out;
  EXPECT_NE(out.find("ATE RMSE"), std::string::npos) << out;
  const auto j = read_json(dir / "e.json");
  EXPECT_EQ(j["alignment"], "se3");
  EXPECT_EQ(j["frames_matched"], 201);
  EXPECT_NEAR(j["ate_rmse_m"].get<double>(), 0.05, 0.002);
  // Frame to frame the offset flips: every relative motion is 0.1 m off.
  EXPECT_NEAR(j["rpe_trans_rmse_m"].get<double>(), 0.1, 0.002);
  EXPECT_NEAR(j["path_length_m"].get<double>(), 2 * M_PI * 5, 0.5);
  EXPECT_TRUE(j["is_loop"].get<bool>());
  ASSERT_FALSE(j["loop_gap_percent"].is_null());
  EXPECT_LT(j["loop_gap_percent"].get<double>(), 0.01);  // both ends carry the same offset
  EXPECT_FALSE(j["kitti"]["t_err_percent"].is_null());
}

TEST(CliEval, Sim3RemovesAMonocularScale) {
  const auto dir = test::temp_dir("cli_eval_sim3");
  const auto gt = loop_trajectory();
  write_tum_trajectory(dir / "gt.txt", gt);
  write_tum_trajectory(dir / "est.txt", moved_with_offset(gt, 0.0, 0.25));
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " eval --gt " + (dir / "gt.txt").string() + " --est " +
                                  (dir / "est.txt").string() + " --align sim3 --json " +
                                  (dir / "e.json").string(),
                              &out),
            0)
      << out;
  const auto j = read_json(dir / "e.json");
  EXPECT_NEAR(j["alignment_scale"].get<double>(), 4.0, 1e-6);
  EXPECT_LT(j["ate_rmse_m"].get<double>(), 1e-6);
  EXPECT_LT(j["rpe_trans_rmse_m"].get<double>(), 1e-6);
}

TEST(CliEval, KittiFilesPairByIndex) {
  const auto dir = test::temp_dir("cli_eval_kitti");
  // 300 m straight ahead at 1 m per frame, the estimate 1% long.
  std::vector<Eigen::Isometry3d> gt, est;
  for (int i = 0; i < 301; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0, 0, i);
    gt.push_back(T);
    T.translation() *= 1.01;
    est.push_back(T);
  }
  write_kitti_poses(dir / "gt.txt", gt);
  write_kitti_poses(dir / "est.txt", est);
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " eval --gt " + (dir / "gt.txt").string() + " --est " +
                                  (dir / "est.txt").string() +
                                  " --format kitti --align none --json " + (dir / "e.json").string(),
                              &out),
            0)
      << out;
  const auto j = read_json(dir / "e.json");
  EXPECT_EQ(j["frames_matched"], 301);
  EXPECT_NEAR(j["kitti"]["t_err_percent"].get<double>(), 1.0, 0.05);
  EXPECT_NEAR(j["drift_percent"].get<double>(), 1.0, 1e-6);
  EXPECT_TRUE(j["loop_gap_percent"].is_null());
  EXPECT_NE(out.find("not a loop"), std::string::npos) << out;
}

// Runs `flexvo eval` with `args`, expects exit status 1 and every needle in the output.
void expect_error(const std::string& args, const std::vector<std::string>& needles) {
  std::string out;
  EXPECT_EQ(test::run_command(cli() + " eval " + args, &out), 1) << args << "\n" << out;
  EXPECT_NE(out.find("error: "), std::string::npos) << out;
  for (const auto& n : needles) EXPECT_NE(out.find(n), std::string::npos) << n << " in:\n" << out;
}

TEST(CliEval, BadInputNamesFileAndField) {
  const auto dir = test::temp_dir("cli_eval_bad");
  const auto gt = loop_trajectory();
  write_tum_trajectory(dir / "gt.txt", gt);
  write_tum_trajectory(dir / "est.txt", gt);
  const std::string g = (dir / "gt.txt").string(), e = (dir / "est.txt").string();

  expect_error("--gt " + (dir / "missing.txt").string() + " --est " + e,
               {"missing.txt", "cannot open"});
  {
    std::ofstream f(dir / "corrupt.txt");
    f << "# timestamp tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n1.1 0 0 zero 0 0 0 1\n";
  }
  expect_error("--gt " + g + " --est " + (dir / "corrupt.txt").string(),
               {"corrupt.txt:3", "expected a number", "zero"});
  {
    std::ofstream f(dir / "short_line.txt");
    f << "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 1\n";
  }
  expect_error("--gt " + g + " --est " + (dir / "short_line.txt").string(),
               {"short_line.txt:2", "expected 8 values"});

  std::vector<Eigen::Isometry3d> poses = poses_only(gt);
  write_kitti_poses(dir / "gt_kitti.txt", poses);
  poses.resize(150);
  write_kitti_poses(dir / "est_kitti.txt", poses);
  expect_error("--format kitti --gt " + (dir / "gt_kitti.txt").string() + " --est " +
                   (dir / "est_kitti.txt").string(),
               {"est_kitti.txt: 150 poses", "gt_kitti.txt has 201"});

  // Non-finite numbers, rotations that are none, times beyond int64 ns, binary garbage: each
  // refused with the file and line.
  struct Bad {
    std::string name, text, format, message;
  };
  const std::string range = "expected a time in seconds within +-9223372035 s (int64 nanoseconds)";
  const Bad bad[] = {
      {"nan_t.txt", "1.0 0 0 0 0 0 0 1\n1.1 nan 0 0 0 0 0 1\n", "tum",
       ":2: expected a finite number, found 'nan'"},
      {"inf_q.txt", "1.0 0 0 0 0 0 0 inf\n", "tum", ":1: expected a finite number, found 'inf'"},
      {"nan_q.txt", "1.0 0 0 0 -nan 0 0 1\n", "tum", ":1: expected a finite number, found '-nan'"},
      {"big_t.txt", "99999999999.5 0 0 0 0 0 0 1\n", "tum", ":1: " + range + ", found '99999999999.5'"},
      {"junk.txt", "1.0 0 \x01\x02\x1b[2J 0 0 0 0 1\n", "tum",
       ":1: expected a number, found '\\x01\\x02\\x1b[2J'"},
      {"inf_k.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 inf 0 1 0 0 0 0 1 0\n", "kitti",
       ":2: expected a finite number, found 'inf'"},
      {"nan_k.txt", "1 0 0 0 0 NaN 0 0 0 0 1 0\n", "kitti", ":1: expected a finite number, found 'NaN'"},
      {"rot_k.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0.5 0 0 0 1 0 0 0 0 1 0\n", "kitti",
       ":2: expected a rotation in the left 3x3 (max|R^T R - I| <= 0.0001, det +1), found "
       "max|R^T R - I| = 0.5, det 1"},
      {"mirror_k.txt", "-1 0 0 0 0 1 0 0 0 0 1 0\n", "kitti",
       ":1: expected a rotation in the left 3x3 (max|R^T R - I| <= 0.0001, det +1), found "
       "max|R^T R - I| = 0, det -1"},
  };
  write_kitti_poses(dir / "gt_k2.txt", std::vector<Eigen::Isometry3d>(2, Eigen::Isometry3d::Identity()));
  for (const auto& b : bad) {
    std::ofstream(dir / b.name, std::ios::binary) << b.text;
    const std::string gt_file = b.format == "kitti" ? (dir / "gt_k2.txt").string() : g;
    expect_error("--format " + b.format + " --gt " + gt_file + " --est " + (dir / b.name).string(),
                 {"error: " + (dir / b.name).string() + b.message + "\n"});
  }

  expect_error("--format xyz --gt " + g + " --est " + e, {"--format", "'xyz'", "tum or kitti"});
  expect_error("--align affine --gt " + g + " --est " + e, {"--align", "'affine'", "se3"});
  expect_error("--gt " + g, {"--gt and --est"});
  expect_error("", {"--run DIR"});

  // Timestamps that never meet.
  std::vector<StampedPose> late = gt;
  for (auto& p : late) p.timestamp_ns += 500'000'000'000LL;
  write_tum_trajectory(dir / "late.txt", late);
  expect_error("--gt " + g + " --est " + (dir / "late.txt").string(),
               {"late.txt", "gt.txt", "matching timestamps"});
  expect_error("--run " + (dir / "no_such_run").string() + " --dataset " + dir.string(),
               {"--run", "no_such_run", "not a folder"});
}

// A fake `flexvo run` output on a small rendered sequence: poses off by a known 2 cm, rig
// parameters by 0.01 deg, one keyframe depth map 1% too far. eval.json must report exactly that.
TEST(CliEval, RunFolderAgainstSyntheticTruth) {
  const auto dir = test::temp_dir("cli_eval_run");
  const fs::path data = dir / "data", run = dir / "run";
  std::string out;
  ASSERT_TRUE(render_small(data, 8));
  const auto dataset = open_dataset(data);
  ASSERT_TRUE(dataset->has_gt_poses());
  ASSERT_TRUE(dataset->has_gt_rig_params());
  ASSERT_TRUE(dataset->has_gt_depth());
  fs::create_directories(run / "keyframes");

  std::vector<StampedPose> est;
  for (size_t i = 0; i < dataset->size(); ++i) {
    Eigen::Isometry3d T = dataset->gt_world_from_rig(i);
    T.translation().x() += i % 2 ? 0.02 : -0.02;
    est.push_back({dataset->timestamp_ns(i), T});
  }
  write_tum_trajectory(run / "trajectory_tum.txt", est);

  ParamTable params;
  params.names = make_rig_model(dataset->gt_rig_model(), dataset->rig())->param_names();
  ASSERT_FALSE(params.names.empty());
  for (size_t i = 0; i < dataset->size(); ++i) {
    params.timestamps_ns.push_back(dataset->timestamp_ns(i));
    std::vector<double> row;
    const Eigen::VectorXd theta = dataset->gt_rig_params(i);
    for (Eigen::Index k = 0; k < theta.size(); ++k) row.push_back(theta[k] * 180 / M_PI + 0.01);
    params.rows.push_back(row);
    // Sigma columns as flexvo run writes them: not parameters, and plotted as a band.
    params.sigma_rows.push_back(std::vector<double>(row.size(), i == 3 ? NAN : 0.02));
  }
  write_param_table(run / "rig_params.csv", params);

  const cv::Mat truth = dataset->gt_inverse_depth(2, 0);
  ASSERT_FALSE(truth.empty());
  write_pfm(run / "keyframes" / "000002_cam0_invdepth.pfm", truth / 1.01);

  ASSERT_EQ(test::run_command(cli() + " eval --plots --run " + run.string() + " --dataset " +
                                  data.string(),
                              &out),
            0)
      << out;
  const auto j = read_json(run / "eval.json");
  EXPECT_EQ(j["alignment"], "se3");  // two cameras
  EXPECT_EQ(j["frames_matched"], 8);
  EXPECT_NEAR(j["ate_rmse_m"].get<double>(), 0.02, 0.002);
  for (const char* key : {"rpe_trans_rmse_m", "rpe_rot_rmse_deg", "drift_percent",
                          "loop_gap_percent", "path_length_m", "kitti"})
    EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_EQ(j["rig_param_rmse_deg"].size(), params.names.size());
  for (const auto& name : params.names)
    EXPECT_NEAR(j["rig_param_rmse_deg"][name].get<double>(), 0.01, 1e-6) << name;
  // The same offsets as camera 1's rotation against camera 0 (every parameter turns it).
  EXPECT_EQ(j["rig_model_estimated"], dataset->gt_rig_model());
  ASSERT_TRUE(j["rig_relative_rotation_rmse_deg"].contains(dataset->rig().cameras[1].name));
  const double rel = j["rig_relative_rotation_rmse_deg"][dataset->rig().cameras[1].name];
  EXPECT_GT(rel, 0.005);
  EXPECT_LT(rel, 0.03);
  EXPECT_NE(out.find("of its rotation against camera 0"), std::string::npos) << out;
  const auto series = read_json(run / "eval_series.json");
  ASSERT_TRUE(series["rig_params_est"].contains("sigma_deg"));
  EXPECT_EQ(series["rig_params_est"]["sigma_deg"][0][0], 0.02);
  EXPECT_TRUE(series["rig_params_est"]["sigma_deg"][3][0].is_null());
  EXPECT_TRUE(j["run_complete"].is_null());  // no summary.json: said on stderr
  EXPECT_NE(out.find("summary.json is missing: cannot tell whether the run completed"),
            std::string::npos)
      << out;
  ASSERT_FALSE(j["depth_recall_3pct"].is_null());
  EXPECT_GT(j["depth_recall_3pct"].get<double>(), 0.99);
  EXPECT_TRUE(fs::exists(run / "depth_eval.json"));
  if (out.find("cannot import matplotlib") == std::string::npos) {
    for (const char* png : {"trajectory_top.png", "translation_error.png", "rig_params.png",
                            "depth_roc.png"})
      EXPECT_GT(fs::file_size(run / "plots" / png), 10000u) << png << "\n" << out;
  }
}

// `flexvo eval depth`: two keyframe maps with known errors, then the bad-input messages.
TEST(CliEval, DepthSubcommandReportsKnownErrors) {
  const auto dir = test::temp_dir("cli_eval_depth");
  const fs::path data = dir / "data", run = dir / "run", empty_run = dir / "empty_run";
  std::string out;
  ASSERT_TRUE(render_small(data, 3));
  const auto dataset = open_dataset(data);
  fs::create_directories(run / "keyframes");
  fs::create_directories(empty_run / "keyframes");
  // cam0: every pixel 1.5% too far; cam1: exact on the left half, none on the right.
  const cv::Mat t0 = dataset->gt_inverse_depth(1, 0), t1 = dataset->gt_inverse_depth(1, 1);
  write_pfm(run / "keyframes" / "000001_cam0_invdepth.pfm", t0 / 1.015);
  cv::Mat half = t1.clone();
  half.colRange(half.cols / 2, half.cols).setTo(std::numeric_limits<float>::quiet_NaN());
  write_pfm(run / "keyframes" / "000001_cam1_invdepth.pfm", half);
  auto finite = [](const cv::Mat& m) {
    size_t n = 0;
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x) n += std::isfinite(m.at<float>(y, x)) && m.at<float>(y, x) > 0;
    return n;
  };
  const size_t n0 = finite(t0), n1 = finite(half);
  ASSERT_GT(n0, 1000u);
  ASSERT_GT(n1, 500u);

  ASSERT_EQ(test::run_command(cli() + " eval depth --run " + run.string() + " --dataset " +
                                  data.string(), &out),
            0)
      << out;
  EXPECT_NE(out.find("keyframe maps     2"), std::string::npos) << out;
  const auto j = read_json(run / "depth_eval.json");
  EXPECT_EQ(j["estimates"].get<size_t>(), n0 + n1);
  EXPECT_NEAR(j["accuracy"]["1"].get<double>(), double(n1) / double(n0 + n1), 1e-9);
  EXPECT_DOUBLE_EQ(j["accuracy"]["2"].get<double>(), 1.0);
  // Every estimate is within 2%, so recall from 2% on is the coverage.
  EXPECT_NEAR(j["recall"]["2"].get<double>(), j["coverage"].get<double>(), 1e-12);
  EXPECT_GT(j["coverage"].get<double>(), 0.6);
  EXPECT_LT(j["coverage"].get<double>(), 0.9);
  ASSERT_EQ(j["keyframes"].size(), 2u);
  EXPECT_DOUBLE_EQ(j["keyframes"]["000001_cam0_invdepth"]["coverage"].get<double>(), 1.0);

  // Exit status 1 for bad input, 2 for a usage error (as every flexvo command).
  auto expect_depth_error = [&](const std::string& args, const std::vector<std::string>& needles,
                                int status = 1) {
    std::string o;
    EXPECT_EQ(test::run_command(cli() + " eval depth " + args, &o), status) << args << "\n" << o;
    for (const auto& n : needles) EXPECT_NE(o.find(n), std::string::npos) << n << "\n" << o;
  };
  expect_depth_error("--run " + (dir / "nope").string() + " --dataset " + data.string(),
                     {"error: --run: ", "nope is not a folder"});
  expect_depth_error("--run " + empty_run.string() + " --dataset " + data.string(),
                     {"empty_run/keyframes: no NNNNNN_camK_invdepth.pfm files"});
  expect_depth_error("--run " + run.string(), {"--dataset is required"}, 2);
  ASSERT_TRUE(render_small(dir / "nodepth", 2, "--no-depth "));
  expect_depth_error("--run " + run.string() + " --dataset " + (dir / "nodepth").string(),
                     {"nodepth: no ground-truth depth"});
}

// A run at image_scale 0.5 writes half-size maps and the half-size rig (run_rig.yaml); eval
// scores them at that size against the truth's nearest samples. Without the run's rig, a map
// of another size is an error naming the file.
TEST(CliEval, DepthOfAHalfScaleRun) {
  const auto dir = test::temp_dir("cli_eval_depth_scaled");
  const fs::path data = dir / "data", run = dir / "run";
  std::string out;
  ASSERT_TRUE(render_small(data, 2));
  const auto dataset = open_dataset(data);
  fs::create_directories(run / "keyframes");
  Rig half = dataset->rig();
  for (auto& cam : half.cameras) cam = scaled_pinhole(cam, 0.5);
  cv::Mat truth;
  cv::resize(dataset->gt_inverse_depth(1, 0), truth, cv::Size(80, 45), 0, 0, cv::INTER_NEAREST);
  const fs::path map = run / "keyframes" / "000001_cam0_invdepth.pfm";
  write_pfm(map, truth / 1.015);  // every pixel 1.5% too far
  const std::string cmd = cli() + " eval depth --run " + run.string() + " --dataset " + data.string();
  ASSERT_EQ(test::run_command(cmd, &out), 1) << out;
  EXPECT_NE(out.find(map.string() + ": 80x45 pixels, but the ground truth is 160x90"),
            std::string::npos)
      << out;
  save_rig(half, run / "run_rig.yaml");
  ASSERT_EQ(test::run_command(cmd, &out), 0) << out;
  const auto j = read_json(run / "depth_eval.json");
  EXPECT_EQ(j["estimates"].get<size_t>(), size_t(cv::countNonZero(truth > 0)));
  EXPECT_DOUBLE_EQ(j["accuracy"]["1"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["accuracy"]["2"].get<double>(), 1.0);
}

}  // namespace
}  // namespace flexvo
