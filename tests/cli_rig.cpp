// `flexvo rig show` / `rig convert` end to end: the baselines of the shared calibrations, JSON
// output, and bad input giving `error: ...` with exit status 1.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace flexvo {
namespace {

using test::cli;

TEST(CliRig, KittiBaseline) {
  FLEXVO_REQUIRE_DATA(dir, "kitti06_f0-50");
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " rig show " + (dir / "calib.txt").string(), &out), 0) << out;
  EXPECT_NE(out.find("cam0 - cam1: 0.537 m"), std::string::npos) << out;
  EXPECT_NE(out.find("cam0: pinhole 1226x370  fx 707.0912"), std::string::npos) << out;
}

TEST(CliRig, EurocTwoFilesBaseline) {
  FLEXVO_REQUIRE_DATA(dir, "euroc_v101_static");
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " rig show " + (dir / "mav0/cam0/sensor.yaml").string() +
                                  " " + (dir / "mav0/cam1/sensor.yaml").string() + " --json",
                              &out),
            0)
      << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["format"], "euroc");
  EXPECT_EQ(j["rig_frame"], "body");
  ASSERT_EQ(j["cameras"].size(), 2u);
  EXPECT_EQ(j["cameras"][1]["model"], "radtan");
  EXPECT_EQ(j["cameras"][0]["distortion"].size(), 4u);
  EXPECT_NEAR(j["distances"][0]["metres"].get<double>(), 0.110, 1e-3);
}

TEST(CliRig, MiddleburyBaselineAndConvert) {
  FLEXVO_REQUIRE_DATA(dir, "middlebury2014_motorcycle_q");
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " rig show " + (dir / "calib.txt").string(), &out), 0) << out;
  EXPECT_NE(out.find("cam0 - cam1: 0.193 m"), std::string::npos) << out;
  const auto tmp = test::temp_dir("cli_rig_convert");
  const std::string yaml = (tmp / "rig.yaml").string();
  ASSERT_EQ(test::run_command(
                cli() + " rig convert " + (dir / "calib.txt").string() + " --out " + yaml, &out),
            0)
      << out;
  ASSERT_EQ(test::run_command(cli() + " rig show " + yaml + " --format flexvo --json", &out), 0)
      << out;
  EXPECT_NEAR(nlohmann::json::parse(out)["distances"][0]["metres"].get<double>(), 0.193001, 1e-12);
}

TEST(CliRig, BadInputExitsWithMessage) {
  const auto tmp = test::temp_dir("cli_rig_bad");
  const std::string missing = (tmp / "missing.yaml").string();
  std::string out;
  EXPECT_EQ(test::run_command(cli() + " rig show " + missing, &out), 1);
  EXPECT_NE(out.find("error: " + missing + ": no such file"), std::string::npos) << out;
  std::ofstream(tmp / "calib.txt") << "P0: 1 2 3\n";
  EXPECT_EQ(test::run_command(cli() + " rig show " + (tmp / "calib.txt").string(), &out), 1);
  EXPECT_NE(out.find(": P0: expected 12 numbers (3x4 row-major), found 3"), std::string::npos)
      << out;
  EXPECT_EQ(test::run_command(cli() + " rig show " + missing + " --format bogus", &out), 1);
  EXPECT_NE(out.find("error: rig format: expected one of auto, flexvo, kalibr, kitti, euroc, "
                     "middlebury, found 'bogus'"),
            std::string::npos)
      << out;
  EXPECT_EQ(test::run_command(cli() + " rig show --help", &out), 0);
  EXPECT_NE(out.find("--json"), std::string::npos);
}

}  // namespace
}  // namespace flexvo
