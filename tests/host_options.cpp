// OdometryOptions from YAML and --set without a device: repeated and unknown keys, oversized
// files, a folder given as the file, and file contents quoted only as a short printable excerpt.
#include <gtest/gtest.h>

#include <fstream>

#include "runtime/error.h"
#include "support/test_support.h"
#include "vo/odometry.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

std::string load_error(const fs::path& path) {
  return test::error_of([&] { OdometryOptions::from_yaml(path); });
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name, std::ios::binary) << text;
  return dir / name;
}

TEST(OptionsYaml, RepeatedKeyIsAnError) {
  const fs::path dir = test::temp_dir("options_repeated");
  const fs::path p = write(dir, "c.yaml", "pan_lambda: 0.1\ntracker:\n  huber_k: 2\n  huber_k: 3\n");
  EXPECT_EQ(load_error(p), p.string() + ": tracker.huber_k: expected once, found again at line 4");
  const fs::path q = write(dir, "d.yaml", "seed: 3\nseed: 4\n");
  EXPECT_EQ(load_error(q), q.string() + ": seed: expected once, found again at line 2");
  const fs::path ok = write(dir, "ok.yaml", "tracker:\n  huber_k: 2\nmapper:\n  max_var: 0.2\n");
  EXPECT_EQ(OdometryOptions::from_yaml(ok).tracker.huber_k, 2);
}

TEST(OptionsYaml, OversizedFileFolderAndGarbage) {
  const fs::path dir = test::temp_dir("options_bad_files");
  const fs::path big = write(dir, "big.yaml", "seed: 3\n#" + std::string(1 << 20, 'x') + "\n");
  EXPECT_EQ(load_error(big), big.string() + ": expected a config file of at most 1 MiB, found " +
                                 std::to_string((1 << 20) + 10) + " bytes");
  EXPECT_EQ(load_error(dir), dir.string() + ": expected a config file, found a folder");
  EXPECT_EQ(load_error(dir / "none.yaml"), (dir / "none.yaml").string() + ": config file not found");
  const fs::path junk =
      write(dir, "junk.yaml", "pan_lambda: \"\x01\x02\x7f" + std::string(80, 'q') + "\"\n");
  EXPECT_EQ(load_error(junk), junk.string() + ": pan_lambda: expected a number, found '\\x01\\x02\\x7f" +
                                  std::string(37, 'q') + "...'");
}

TEST(OptionsSet, NonFiniteAndMalformedValues) {
  OdometryOptions o;
  auto error_of = [&](const std::string& key, const std::string& value) {
    return test::error_of([&] { o.set(key, value, "--set"); });
  };
  // The stream parse refuses nan and inf spellings outright; 1e999 overflows.
  EXPECT_EQ(error_of("tracker.huber_k", "1e999"),
            "--set: tracker.huber_k: expected a number, found '1e999'");
  EXPECT_EQ(error_of("tracker.huber_k", "nan"),
            "--set: tracker.huber_k: expected a number, found 'nan'");
  EXPECT_EQ(error_of("tracker.huber_k", "-inf"),
            "--set: tracker.huber_k: expected a number, found '-inf'");
  EXPECT_EQ(error_of("seed", "-1"), "--set: seed: expected a non-negative integer, found '-1'");
  EXPECT_EQ(error_of("pyramid_levels", "3x"), "--set: pyramid_levels: expected an integer, found '3x'");
  EXPECT_EQ(error_of("no_such", "1"), "--set: unknown option 'no_such'");
}

TEST(OptionsSet, PanResettleKeyframes) {
  OdometryOptions o;
  EXPECT_EQ(o.pan_resettle_keyframes, 50);
  o.set("pan_resettle_keyframes", "0", "--set");  // 0 turns it off
  EXPECT_EQ(o.pan_resettle_keyframes, 0);
  o.pan_resettle_keyframes = -2;
  EXPECT_EQ(test::error_of([&] { o.validate("--set"); }),
            "--set: pan_resettle_keyframes: expected an integer >= 0 (0: off), found -2");
}

TEST(OptionsSet, InitialPanSecondDistance) {
  OdometryOptions o;
  EXPECT_EQ(o.initial_pan_second_distance, 0.24);
  o.set("initial_pan_second_distance", "0", "--set");  // 0 turns the second look off
  EXPECT_EQ(o.initial_pan_second_distance, 0.0);
  o.initial_pan_second_distance = -0.1;
  EXPECT_EQ(test::error_of([&] { o.validate("--set"); }),
            "--set: initial_pan_second_distance: expected a distance >= 0 (0: off), found -0.1");
  EXPECT_EQ(test::error_of([&] { o.set("initial_pan_second_distance", "x", "--set"); }),
            "--set: initial_pan_second_distance: expected a number, found 'x'");
}

TEST(OptionsSet, DepthVarianceWeighting) {
  OdometryOptions o;
  EXPECT_EQ(o.tracker.depth_variance_weighting, "cross");
  for (const char* v : {"off", "all", "cross"}) {
    o.set("tracker.depth_variance_weighting", v, "--set");
    EXPECT_EQ(o.tracker.depth_variance_weighting, v);
    EXPECT_NO_THROW(o.validate("--set"));
  }
  o.set("tracker.depth_variance_weighting", "true", "--set");
  EXPECT_EQ(test::error_of([&] { o.validate("--set"); }),
            "--set: tracker.depth_variance_weighting: expected off, cross or all, got 'true'");
}

}  // namespace
}  // namespace flexvo
