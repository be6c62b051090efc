// `flexvo synth` end to end: --list, a small render read back, and bad arguments giving
// `error: ...` with exit status 1 and no dataset.yaml (nothing passed off as complete).
#include <gtest/gtest.h>

#include <filesystem>

#include "support/test_support.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

using test::cli;

TEST(CliSynth, ListsPresets) {
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " synth --list", &out), 0) << out;
  for (const char* p : {"paper-720p", "flex-3deg", "kitti-like", "ladybug6", "mono"})
    EXPECT_NE(out.find(p), std::string::npos) << p << "\n" << out;
  EXPECT_NE(out.find("1280x720"), std::string::npos) << out;
}

TEST(CliSynth, Help) {
  std::string out;
  ASSERT_EQ(test::run_command(cli() + " synth --help", &out), 0) << out;
  for (const char* o : {"--frames", "--seed", "--size", "--flex-deg", "--noise", "--out"})
    EXPECT_NE(out.find(o), std::string::npos) << o;
}

TEST(CliSynth, SmallRenderWithProgress) {
  const fs::path dir = test::temp_dir("cli_synth_small");
  std::string out;
  ASSERT_EQ(
      test::run_command(
          cli() + " synth --preset flex-3deg --frames 3 --size 64x64 --seed 3 --noise 1 --out " +
              (dir / "seq").string(),
          &out),
      0)
      << out;
  EXPECT_NE(out.find("synth: frame 3/3 (100%)"), std::string::npos) << out;
  EXPECT_NE(out.find("wrote 3 frames x 2 cameras"), std::string::npos) << out;
  for (const char* f :
       {"dataset.yaml", "rig.yaml", "times.txt", "poses.txt", "rig_params_gt.csv",
        "cam_from_rig_gt.txt", "image_0/000002.png", "image_1/000000.png", "depth_1/000002.pfm"})
    EXPECT_TRUE(fs::exists(dir / "seq" / f)) << f;
  EXPECT_FALSE(fs::exists(dir / "seq" / "calib.txt"));  // flexed cameras are not KITTI-parallel
}

TEST(CliSynth, BadArguments) {
  const fs::path dir = test::temp_dir("cli_synth_bad");
  struct Case {
    std::string args, message;
  } cases[] = {
      {"synth --preset paper-720p", "--out: required"},
      {"synth --preset nope --out " + (dir / "a").string(), "unknown preset 'nope'"},
      {"synth --size 12 --out " + (dir / "b").string(), "--size: expected WxH"},
      {"synth --size 8x8 --out " + (dir / "c").string(), "--size: expected WxH with 16 <= W"},
      {"synth --frames -3 --out " + (dir / "d").string(), "--frames: expected 1 to 100000"},
      {"synth --preset mono --flex-deg 1 --out " + (dir / "e").string(), "one camera"},
      {"synth --noise -1 --out " + (dir / "f").string(), "--noise"},
      {"synth --flex-model wobbly --out " + (dir / "g").string(), "--flex-model"},
      // Exact messages: 0 frames is not the preset's default, non-finite numbers are refused.
      {"synth --frames 0 --out " + (dir / "h").string(),
       "error: --frames: expected 1 to 100000, found 0\n"},
      {"synth --flex-deg nan --out " + (dir / "i").string(),
       "error: --flex-deg: expected degrees in [0, 20], found nan\n"},
      {"synth --flex-deg inf --out " + (dir / "j").string(),
       "error: --flex-deg: expected degrees in [0, 20], found inf\n"},
      {"synth --noise nan --out " + (dir / "k").string(),
       "error: --noise: expected a sigma in [0, 100], found nan\n"},
      {"synth --exposure -inf --out " + (dir / "l").string(),
       "error: --exposure: expected a relative amplitude in [0, 0.5], found -inf\n"},
      {"synth --vignette nan --out " + (dir / "m").string(),
       "error: --vignette: expected a fraction in [0, 0.9], found nan\n"},
      {"synth --size 99999999999x5 --out " + (dir / "n").string(),
       "error: --size: expected WxH (e.g. 640x360), found '99999999999x5'\n"},
  };
  for (const auto& c : cases) {
    std::string out;
    EXPECT_EQ(test::run_command(cli() + " " + c.args, &out), 1) << c.args << "\n" << out;
    EXPECT_NE(out.find("error: "), std::string::npos) << out;
    EXPECT_NE(out.find(c.message), std::string::npos) << c.args << "\n" << out;
  }
  for (const char* d : {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "m", "n"})
    EXPECT_FALSE(fs::exists(dir / d / "dataset.yaml"));
}

TEST(CliSynth, UnwritableOutput) {
  std::string out;
  EXPECT_EQ(test::run_command(
                cli() + " synth --preset mono --frames 1 --size 32x24 --out /proc/flexvo_no", &out),
            1)
      << out;
  EXPECT_NE(out.find("error: --out: cannot create folder /proc/flexvo_no"), std::string::npos)
      << out;
}

}  // namespace
}  // namespace flexvo
