// Every subcommand answers --help (exit 0, its usage line), and --version prints the version.
#include <gtest/gtest.h>

#include "support/test_support.h"

namespace flexvo {
namespace {

TEST(CliHelp, EverySubcommandHasHelp) {
  const std::vector<std::string> commands = {
      "",           "devices",     "bench",     "bench kernels", "bench track", "bench map",
      "bench run",  "rig",         "rig show",  "rig convert",   "synth",       "run",
      "eval"};
  for (const auto& c : commands) {
    std::string out;
    const int rc = test::run_command(test::cli_path().string() + " " + c + " --help", &out);
    EXPECT_EQ(rc, 0) << c << ": " << out;
    EXPECT_NE(out.find("Usage:"), std::string::npos) << c << ": " << out;
    EXPECT_NE(out.find("-h,--help"), std::string::npos) << c;
  }
}

TEST(CliHelp, VersionAndUnknownCommand) {
  std::string out;
  EXPECT_EQ(test::run_command(test::cli_path().string() + " --version", &out), 0);
  EXPECT_EQ(out, "flexvo 0.1.0\n");
  EXPECT_EQ(test::run_command(test::cli_path().string() + " frobnicate", &out), 2);
  EXPECT_NE(out.find("frobnicate"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(test::cli_path().string(), &out), 2);
}

TEST(CliHelp, DevicesListsTheDevice) {
  std::string out;
  ASSERT_EQ(test::run_command(test::cli_path().string() + " devices", &out), 0) << out;
  EXPECT_NE(out.find("* ["), std::string::npos) << out;
  EXPECT_NE(out.find(test::context().info().name), std::string::npos) << out;
  ASSERT_EQ(test::run_command("FLEXVO_DEVICE=nonexistent-gpu " + test::cli_path().string() +
                                  " devices", &out), 1);
  EXPECT_NE(out.find("error: FLEXVO_DEVICE=nonexistent-gpu matches no usable Vulkan device"),
            std::string::npos) << out;
}

TEST(CliHelp, BenchKernelsPrintsFiguresAndJson) {
  const auto dir = test::temp_dir("cli_bench");
  std::string out;
  ASSERT_EQ(test::run_command(test::cli_path().string() + " bench kernels --repeats 2 --size 64x48 --json " +
                                  (dir / "b.json").string(), &out), 0) << out;
  EXPECT_NE(out.find("device: " + test::context().info().name), std::string::npos) << out;
  EXPECT_NE(out.find("64x48      reduce29"), std::string::npos) << out;
  EXPECT_TRUE(std::filesystem::exists(dir / "b.json"));
  EXPECT_EQ(test::run_command(test::cli_path().string() + " bench kernels --size 0x5", &out), 1);
  EXPECT_NE(out.find("error: --size: expected WxH with integers >= 1, found '0x5'"), std::string::npos);
}

}  // namespace
}  // namespace flexvo
