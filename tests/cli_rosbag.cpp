// `flexvo run BAG.bag --topics ...` end to end: frames of the shared EuRoC sequence written to a
// bag in the test (mono8 Image, and one topic as PNG CompressedImage) give exactly the trajectory
// of the same frames from the EuRoC folder; bad input is refused by name before --out is touched.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "support/test_support.h"
#include "vo/io/dataset.h"

#ifdef FLEXVO_HAVE_ROSBAG
#include "support/rosbag_writer.h"
#endif

namespace flexvo {
namespace {

namespace fs = std::filesystem;

using test::cli;

TEST(CliRosbag, HelpDocumentsTheBagOptions) {
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run --help", &text), 0) << text;
  for (const char* want :
       {"ROS 1 bag (FILE.bag, with --topics and --rig)", "--topics", "one per camera in rig order",
        "paired by header stamp within 2 ms", "--gt", "TUM, EuRoC CSV or KITTI"})
    EXPECT_NE(text.find(want), std::string::npos) << want << "\n" << text;
}

// Refused whether or not this build reads bags: --topics and --gt belong to a bag.
TEST(CliRosbag, BagOptionsWithoutABagAreRefused) {
  const fs::path dir = test::temp_dir("cli_rosbag_options");
  const fs::path out = dir / "out";
  const std::string o = " --out " + out.string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {" run " + dir.string() + " --topics /cam0/image_raw" + o,
       "--topics: only with a ROS bag (a file ending in .bag), not with '" + dir.string() + "'"},
      {" run --topics /cam0/image_raw" + o,
       "--topics: only with a ROS bag (a file ending in .bag), not with no input"},
      {" run --video a.mkv --rig rig.yaml --topics /cam0/image_raw" + o,
       "--topics: only with a ROS bag (a file ending in .bag), not with --video"},
      {" run " + dir.string() + " --gt gt.txt" + o,
       "--gt: only with a ROS bag (a dataset folder brings its own ground truth)"},
  };
  for (const auto& [args, message] : cases) {
    std::string text;
    EXPECT_NE(test::run_command(cli() + args, &text), 0) << args;
    EXPECT_EQ(text, "error: " + message + "\n") << args;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

#ifndef FLEXVO_HAVE_ROSBAG

TEST(CliRosbag, BuiltWithoutBagInputSaysSo) {
  const auto out = test::temp_dir("cli_rosbag_missing") / "out";
  std::string text;
  EXPECT_NE(test::run_command(cli() +
                                  " run V1_01_easy.bag --topics /cam0/image_raw,/cam1/image_raw "
                                  "--rig rig.yaml --out " +
                                  out.string(),
                              &text),
            0);
  EXPECT_EQ(text,
            "error: flexvo was built without ROS bag input (librosbag-storage-dev not found)\n");
  EXPECT_FALSE(fs::exists(out));
}

#else

using test::read_text;

// The run options of every run: the fast rigid L2L+S of tests/cli_run.cpp.
constexpr const char* kRunOptions = " --pairs L2L+S --rig-model rigid --quiet";
// Frames [kFirst, kEnd) of the EuRoC folder are the bag's frames 0.. (10 frames).
constexpr size_t kFirst = 3, kEnd = 13;
constexpr const char* kTopics = " --topics /cam0/image_raw,/cam1/image_raw";

std::string euroc_rig(const fs::path& euroc) {
  return " --rig " + (euroc / "mav0/cam0/sensor.yaml").string() + "," +
         (euroc / "mav0/cam1/sensor.yaml").string();
}

// The EuRoC bundles [kFirst, kEnd) as a bag, at the bundles' stamps; camera 1 as PNG
// CompressedImage messages when `compressed`.
fs::path write_euroc_bag(const fs::path& euroc, bool compressed) {
  const auto ds = open_dataset(euroc);
  std::vector<test::BagMessage> messages;
  for (size_t i = kFirst; i < kEnd; ++i) {
    const FrameBundle b = ds->frame(i);
    for (int c = 0; c < 2; ++c) {
      test::BagMessage m;
      m.topic = "/cam" + std::to_string(c) + "/image_raw";
      m.stamp_ns = b.timestamp_ns;
      const cv::Mat& img = b.images[c];
      if (compressed && c == 1) {
        m.compressed = true;
        m.encoding = "png";
        EXPECT_TRUE(cv::imencode(".png", img, m.data));
      } else {
        m.width = img.cols;
        m.height = img.rows;
        m.step = img.cols;
        const cv::Mat packed = img.clone();
        m.data.assign(packed.data, packed.data + packed.total());
      }
      messages.push_back(std::move(m));
    }
  }
  const fs::path bag =
      test::temp_dir(compressed ? "cli_rosbag_png" : "cli_rosbag_mono8") / "euroc.bag";
  test::write_bag(bag, messages);
  return bag;
}

// The folder run both bag runs are held against (once per test binary).
const fs::path& folder_run(const fs::path& euroc) {
  static const fs::path out = [&] {
    const fs::path o = test::temp_dir("cli_rosbag_folder");
    std::string text;
    EXPECT_EQ(
        test::run_command(cli() + " run " + euroc.string() + " --frames " + std::to_string(kFirst) +
                              ":" + std::to_string(kEnd) + " --out " + o.string() + kRunOptions,
                          &text),
        0)
        << text;
    return o;
  }();
  return out;
}

void expect_same_run(const fs::path& from_bag, const fs::path& from_folder) {
  for (const char* f : {"trajectory_tum.txt", "trajectory_kitti.txt", "rig_params.csv"}) {
    const std::string want = read_text(from_folder / f);
    EXPECT_FALSE(want.empty()) << f;
    EXPECT_EQ(read_text(from_bag / f), want) << f;
  }
}

// Runs flexvo on the EuRoC frames written as a bag (PNG CompressedImage messages when
// `compressed`) and expects the folder run's outputs.
void expect_bag_run_matches_folder(const fs::path& euroc, bool compressed, const std::string& name) {
  const fs::path bag = write_euroc_bag(euroc, compressed);
  const fs::path out = test::temp_dir(name);
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run " + bag.string() + kTopics + euroc_rig(euroc) +
                                  " --gt " + (euroc / "groundtruth_tum.txt").string() + " --out " +
                                  out.string() + kRunOptions,
                              &text),
            0)
      << text;
  EXPECT_EQ(text, "");  // every message paired: no warning
  expect_same_run(out, folder_run(euroc));
}

// The test: the same frames from a bag and from the folder give the same trajectory, to
// the last digit (the bag run takes the folder's ground truth with --gt, so both start at its
// pose).
TEST(CliRosbag, MatchesTheEurocFolderRunExactly) {
  FLEXVO_REQUIRE_DATA(euroc, "euroc_v101_static");
  expect_bag_run_matches_folder(euroc, false, "cli_rosbag_run_mono8");
}

TEST(CliRosbag, CompressedTopicMatchesTheFolderRunToo) {
  FLEXVO_REQUIRE_DATA(euroc, "euroc_v101_static");
  expect_bag_run_matches_folder(euroc, true, "cli_rosbag_run_png");
}

// Each problem is refused with its message, before the output folder exists.
TEST(CliRosbag, BadInputIsRefusedBeforeTheOutputFolder) {
  const fs::path dir = test::temp_dir("cli_rosbag_bad");
  std::vector<test::BagMessage> messages;
  for (int i = 0; i < 3; ++i) {
    for (int c = 0; c < 2; ++c) {
      test::BagMessage m;
      m.topic = "/cam" + std::to_string(c) + "/image_raw";
      m.stamp_ns = 1'000'000'000 + i * 50'000'000;
      m.width = 64;
      m.height = 48;
      m.step = 64;
      m.data.resize(64 * 48);
      for (size_t k = 0; k < m.data.size(); ++k)
        m.data[k] = static_cast<uint8_t>((k * 2654435761u + c * 97 + i) >> 13);
      messages.push_back(m);
    }
  }
  const fs::path bag = dir / "small.bag";
  test::write_bag(bag, messages);
  const fs::path rig = dir / "rig.yaml";
  std::string text;
  ASSERT_EQ(test::run_command(cli() +
                                  " synth --preset kitti-like --frames 2 --size 64x48 --quiet "
                                  "--out " +
                                  (dir / "seq").string(),
                              &text),
            0)
      << text;
  fs::copy_file(dir / "seq" / "rig.yaml", rig, fs::copy_options::overwrite_existing);
  const fs::path out = dir / "out";
  const std::string o = " --out " + out.string();
  const std::string r = " --rig " + rig.string();
  const std::string b = bag.string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {" run " + b + kTopics + o,
       b + ": a ROS bag needs --rig FILE (the calibration of the cameras, one --topics entry per "
           "camera)"},
      {" run " + b + kTopics + r + " --format euroc" + o,
       "--format: only for a dataset folder, not with a ROS bag"},
      {" run " + b + kTopics + r + " --fps 10" + o,
       "--fps: only with --video (a ROS bag has header stamps)"},
      {" run " + b + " --topics /cam0/image_raw," + r + o,
       "--topics: expected comma-separated topics, found an empty one in '/cam0/image_raw,'"},
      {" run " + (dir / "none.bag").string() + kTopics + r + o,
       (dir / "none.bag").string() + ": ROS bag not found"},
      {" run " + b + " --topics /cam0/image_raw,/cam1/image_rect" + r + o,
       b + ": no topic /cam1/image_rect in the bag (its image topics: /cam0/image_raw "
           "(sensor_msgs/Image, 3 messages), /cam1/image_raw (sensor_msgs/Image, 3 messages))"},
      {" run " + b + " --topics /cam0/image_raw" + r + o,
       rig.string() + ": has 2 camera(s) but 1 topic(s) were given (expected one image topic "
                      "per camera, in rig order)"},
      {" run " + b + kTopics + r + " --gt " + (dir / "gt.csv").string() + o,
       (dir / "gt.csv").string() + ": ground-truth file not found"},
  };
  for (const auto& [args, message] : cases) {
    EXPECT_NE(test::run_command(cli() + args, &text), 0) << args;
    EXPECT_EQ(text, "error: " + message + "\n") << args;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
  // And a good run of the same bag, to show that the cases above fail for their reason only.
  EXPECT_EQ(test::run_command(cli() + " run " + b + kTopics + r + o + kRunOptions, &text), 0)
      << text;
  EXPECT_TRUE(fs::exists(out / "trajectory_tum.txt"));
}

#endif

}  // namespace
}  // namespace flexvo
