// `flexvo run` end to end through the command line: outputs, oracle modes and bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace flexvo {
namespace {

std::string cli() { return test::cli_path().string(); }

const std::filesystem::path& dataset() {
  static const std::filesystem::path dir = [] {
    auto d = test::temp_dir("cli_run_data");
    std::string out;
    const int rc = test::run_command(cli() + " synth --preset kitti-like --frames 8 --size 310x94 --quiet --out " +
                                         d.string(), &out);
    EXPECT_EQ(rc, 0) << out;
    return d;
  }();
  return dir;
}

TEST(CliRun, WritesEveryOutput) {
  const auto out = test::temp_dir("cli_run_out");
  // A keyframe map left by an earlier run into the same folder is removed (and said so), so
  // flexvo eval never scores it with this run's.
  std::filesystem::create_directories(out / "keyframes");
  std::ofstream(out / "keyframes" / "000999_cam0_invdepth.pfm") << "stale";
  std::ofstream(out / "keyframes" / "notes.txt") << "kept";
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run " + dataset().string() + " --out " + out.string() +
                                  " --pairs L2L+S --rig-model rigid",
                              &text),
            0)
      << text;
  EXPECT_FALSE(std::filesystem::exists(out / "keyframes" / "000999_cam0_invdepth.pfm"));
  EXPECT_TRUE(std::filesystem::exists(out / "keyframes" / "notes.txt"));
  EXPECT_NE(text.find("note: removed 1 keyframe files of an earlier run"), std::string::npos)
      << text;
  for (const char* f : {"trajectory_tum.txt", "trajectory_kitti.txt", "rig_params.csv",
                        "frames.jsonl", "cloud.ply", "summary.json",
                        "keyframes/000000_cam0_invdepth.pfm", "keyframes/000000_cam1_invdepth.png"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  std::ifstream s(out / "summary.json");
  const auto summary = nlohmann::json::parse(s);
  EXPECT_EQ(summary["frames"], 8);
  EXPECT_EQ(summary["complete"], true);
  EXPECT_GE(summary["keyframes"].get<int>(), 1);
  EXPECT_FALSE(summary["device"].get<std::string>().empty());
  // One TUM line per frame; the first pose is the ground truth's first (identity here).
  std::ifstream tum(out / "trajectory_tum.txt");
  int lines = 0;
  for (std::string line; std::getline(tum, line);) lines += !line.empty() && line[0] != '#';
  EXPECT_EQ(lines, 8);
  std::ifstream jl(out / "frames.jsonl");
  std::string first;
  std::getline(jl, first);
  EXPECT_EQ(nlohmann::json::parse(first)["status"], "initialising");
  EXPECT_NE(text.find("options as used:"), std::string::npos);
}

TEST(CliRun, OracleDepthAndPoses) {
  const auto data = test::temp_dir("cli_run_oracle_data");
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " synth --preset kitti-like --frames 4 --size 310x94 --quiet --out " +
                                  data.string(), &text), 0) << text;
  const auto a = test::temp_dir("cli_run_oracle_depth");
  ASSERT_EQ(test::run_command(cli() + " run " + data.string() + " --out " + a.string() +
                                  " --oracle-depth --quiet", &text), 0) << text;
  const auto b = test::temp_dir("cli_run_oracle_poses");
  ASSERT_EQ(test::run_command(cli() + " run " + data.string() + " --out " + b.string() +
                                  " --oracle-poses --quiet", &text), 0) << text;
  // With oracle poses the trajectory is the truth exactly.
  ASSERT_EQ(test::run_command(cli() + " eval --run " + b.string() + " --dataset " + data.string(),
                              &text), 0) << text;
  std::ifstream f(b / "eval.json");
  EXPECT_LT(nlohmann::json::parse(f)["ate_rmse_m"].get<double>(), 1e-6);
}

struct BadCase {
  const char* name;
  std::string args;
  std::string message;
};

TEST(CliRun, BadInputGivesClearErrors) {
  const auto out = test::temp_dir("cli_run_bad");
  const auto cfg = out / "bad.yaml";
  std::ofstream(cfg) << "tracker:\n  huber: 2\n";
  const auto wrong = test::temp_dir("cli_run_wrong_size");
  std::filesystem::copy(dataset(), wrong, std::filesystem::copy_options::recursive);
  // An image whose size differs from the calibration.
  std::ofstream(wrong / "image_1" / "000003.png") << "not a png";
  const std::string d = dataset().string();
  const std::vector<BadCase> cases = {
      {"missing dataset", " run /nonexistent/data --out " + out.string(), "/nonexistent/data"},
      {"unknown option", " run " + d + " --out " + out.string() + " --bogus", "--bogus"},
      {"unknown config key", " run " + d + " --out " + out.string() + " --config " + cfg.string(),
       "unknown option 'tracker.huber'"},
      {"pair names a missing camera", " run " + d + " --out " + out.string() + " --pairs 0-3",
       "error: tracking_pairs: '0-3' names camera 3 but the rig has 2 camera(s) (0..1)"},
      {"bad frame range", " run " + d + " --out " + out.string() + " --frames 9:3",
       "error: --frames: range '9:3' selects no frame of the 8 in the dataset"},
      {"unwritable output", " run " + d + " --out /proc/flexvo_out",
       "error: /proc/flexvo_out: cannot create the output folder"},
      {"bad --set", " run " + d + " --out " + out.string() + " --set tracker.huber_k=x",
       "error: --set: tracker.huber_k: expected a number, found 'x'"},
      {"corrupt image", " run " + wrong.string() + " --out " + out.string() + " --quiet",
       "000003.png"},
  };
  for (const auto& c : cases) {
    std::string text;
    const int rc = test::run_command(cli() + c.args, &text);
    EXPECT_NE(rc, 0) << c.name;
    EXPECT_LT(rc, 128) << c.name << ": killed by a signal? " << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.name << ": " << text;
  }
}

}  // namespace
}  // namespace flexvo
