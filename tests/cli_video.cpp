// `flexvo run --video` end to end: a synthetic sequence written to lossless videos in the test
// gives exactly the trajectory of the same run from its PNG folder; bad input is refused by
// name before --out is touched.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "support/test_support.h"
#include "support/video_writer.h"
#include "vo/io/dataset.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

using test::cli;

TEST(CliVideo, HelpDocumentsTheVideoOptions) {
  std::string text;
  ASSERT_EQ(test::run_command(cli() + " run --help", &text), 0) << text;
  for (const char* want :
       {"--video", "one per camera in rig order", "--rig", "any format `flexvo rig show` reads",
        "--fps", "frame i is at i / F seconds"})
    EXPECT_NE(text.find(want), std::string::npos) << want << "\n" << text;
}

#ifndef FLEXVO_HAVE_VIDEOIO

TEST(CliVideo, BuiltWithoutVideoInputSaysSo) {
  const auto out = test::temp_dir("cli_video_missing") / "out";
  std::string text;
  EXPECT_NE(test::run_command(
                cli() + " run --video a.mkv,b.mkv --rig rig.yaml --out " + out.string(), &text),
            0);
  EXPECT_EQ(text, "error: flexvo was built without video input (OpenCV videoio not found)\n");
  EXPECT_FALSE(fs::exists(out));
}

#else

using test::read_text;

// The run options of both runs: the fast rigid L2L+S of tests/cli_run.cpp.
constexpr const char* kRunOptions = " --pairs L2L+S --rig-model rigid --quiet";

// kitti-like at 310x94, 10 frames at the preset's 10 Hz, and its two cameras as FFV1 videos.
struct VideoSequence {
  fs::path folder;
  std::vector<fs::path> videos;
  std::string video_list() const { return videos[0].string() + "," + videos[1].string(); }
};

const VideoSequence& sequence() {
  static const VideoSequence seq = [] {
    VideoSequence s;
    s.folder = test::temp_dir("cli_video_data");
    std::string out;
    const int rc = test::run_command(cli() +
                                         " synth --preset kitti-like --frames 10 --size "
                                         "310x94 --quiet --out " +
                                         s.folder.string(),
                                     &out);
    EXPECT_EQ(rc, 0) << out;
    s.videos = test::videos_from_sequence(s.folder, 2, 10, 10, test::temp_dir("cli_video_files"));
    return s;
  }();
  return seq;
}

// The test: the same frames from videos and from PNGs give the same trajectory, to the
// last digit, with --fps and with the container's timestamps (Matroska's milliseconds are exact
// at 10 Hz).
TEST(CliVideo, MatchesTheFolderRunExactly) {
  const VideoSequence& seq = sequence();
  const auto from_png = test::temp_dir("cli_video_png");
  std::string text;
  ASSERT_EQ(test::run_command(
                cli() + " run " + seq.folder.string() + " --out " + from_png.string() + kRunOptions,
                &text),
            0)
      << text;
  for (const std::string fps : {" --fps 10", ""}) {
    const auto from_video = test::temp_dir("cli_video_mkv" + std::to_string(fps.size()));
    ASSERT_EQ(test::run_command(cli() + " run --video " + seq.video_list() + " --rig " +
                                    (seq.folder / "rig.yaml").string() + fps + " --out " +
                                    from_video.string() + kRunOptions,
                                &text),
              0)
        << text;
    for (const char* f : {"trajectory_tum.txt", "trajectory_kitti.txt", "rig_params.csv"}) {
      const std::string want = read_text(from_png / f);
      EXPECT_FALSE(want.empty()) << f;
      EXPECT_EQ(read_text(from_video / f), want) << f << " (" << fps << ")";
    }
  }
}

// The shared libraries a run initialises, from the dynamic loader's own trace (glibc's
// LD_DEBUG=libs: "calling init: PATH" once per library).
std::vector<std::string> libraries_initialised(const std::string& args, std::string* text) {
  EXPECT_EQ(test::run_command("LD_DEBUG=libs " + cli() + args, text), 0) << *text;
  std::vector<std::string> libs;
  std::istringstream in(*text);
  for (std::string line; std::getline(in, line);) {
    const size_t at = line.find("calling init: ");
    if (at != std::string::npos) libs.push_back(line.substr(at + 14));
  }
  return libs;
}

bool any_contains(const std::vector<std::string>& libs, const std::string& part) {
  return std::any_of(libs.begin(), libs.end(),
                     [&](const std::string& l) { return l.find(part) != std::string::npos; });
}

// A run from image files loads neither OpenCV's imgcodecs nor its videoio (with what they pull
// in, about 58 MiB of resident memory: vo/io/image_file.h); a video run loads videoio through
// flexvo's capture module, found in the build tree.
TEST(CliVideo, OnlyAVideoRunLoadsOpenCvVideoio) {
  const VideoSequence& seq = sequence();
  std::string text;
  const auto folder_run = libraries_initialised(
      " run " + seq.folder.string() + " --frames 0:3 --out " +
          test::temp_dir("cli_video_libs_png").string() + kRunOptions,
      &text);
  EXPECT_TRUE(any_contains(folder_run, "libopencv_core")) << text;  // the trace is there
  EXPECT_TRUE(any_contains(folder_run, "libpng16")) << text;
  for (const char* lib : {"libopencv_imgcodecs", "libopencv_videoio", "libflexvo_capture", "libgdal",
                          "libavcodec"})
    EXPECT_FALSE(any_contains(folder_run, lib)) << lib;
  const auto video_run = libraries_initialised(
      " run --video " + seq.video_list() + " --rig " + (seq.folder / "rig.yaml").string() +
          " --frames 0:3 --out " + test::temp_dir("cli_video_libs_mkv").string() + kRunOptions,
      &text);
  EXPECT_TRUE(any_contains(video_run, "lib/flexvo/libflexvo_capture.so")) << text;
  EXPECT_TRUE(any_contains(video_run, "libopencv_videoio")) << text;
}

// Each problem is refused with its message, before the output folder exists.
TEST(CliVideo, BadInputIsRefusedBeforeTheOutputFolder) {
  const VideoSequence& seq = sequence();
  const std::string rig = (seq.folder / "rig.yaml").string();
  const std::string left = seq.videos[0].string();
  const fs::path dir = test::temp_dir("cli_video_bad");
  const fs::path text_file = dir / "notes.mkv";
  std::ofstream(text_file) << "not a video\n";
  const fs::path short_video = dir / "short.mkv";
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 9; ++i) frames.push_back(cv::Mat(94, 310, CV_8UC1, cv::Scalar(i * 20)));
  ASSERT_TRUE(test::write_lossless_video(short_video, frames, 10));
  const fs::path small_video = dir / "small.mkv";
  frames.assign(10, cv::Mat(48, 64, CV_8UC1, cv::Scalar(128)));
  ASSERT_TRUE(test::write_lossless_video(small_video, frames, 10));
  const fs::path out = dir / "out";
  const std::string o = " --out " + out.string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {" run --video " + left + "," + left + o,
       "--video: needs --rig FILE (the calibration of the cameras, one video per camera)"},
      {" run " + seq.folder.string() + " --video " + seq.video_list() + " --rig " + rig + o,
       "--video: excludes a dataset folder ('" + seq.folder.string() + "'); give one or the other"},
      {" run " + seq.folder.string() + " --rig " + rig + o,
       "--rig: only with --video or a ROS bag (a dataset folder brings its own calibration)"},
      {" run " + seq.folder.string() + " --fps 10" + o,
       "--fps: only with --video (a dataset folder has its timestamps)"},
      {" run" + o, "dataset: expected a dataset folder, or --video with one file per camera"},
      {" run --video " + seq.video_list() + " --rig " + rig + " --fps=-5" + o,
       "--fps: expected frames per second > 0, found -5"},
      {" run --video " + seq.video_list() + " --rig " + rig + " --format kitti" + o,
       "--format: only for a dataset folder, not with --video"},
      {" run --video " + left + ", --rig " + rig + o,
       "--video: expected comma-separated file names, found an empty one in '" + left + ",'"},
      {" run --video " + left + " --rig " + rig + o,
       rig + ": has 2 camera(s) but 1 video file(s) were given (expected one per camera, in rig "
             "order)"},
      {" run --video " + left + "," + (dir / "none.mkv").string() + " --rig " + rig + o,
       (dir / "none.mkv").string() + ": video file not found"},
      {" run --video " + left + "," + text_file.string() + " --rig " + rig + o,
       text_file.string() + ": cannot read video (not a video, or a container or codec this "
                            "OpenCV and FFmpeg do not read)"},
      {" run --video " + left + "," + short_video.string() + " --rig " + rig + o,
       short_video.string() + ": has 9 frames but " + left +
           " has 10 (expected the same number in every camera's video, paired in lockstep)"},
      {" run --video " + small_video.string() + "," + left + " --rig " + rig + o,
       small_video.string() + ": frame 0 is 64x48 but the calibration of cam0 says 310x94"},
  };
  for (const auto& [args, message] : cases) {
    std::string text;
    EXPECT_NE(test::run_command(cli() + args, &text), 0) << args;
    EXPECT_NE(text.find("error: " + message + "\n"), std::string::npos)
        << args << "\nwant: " << message << "\ngot:  " << text;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

#endif

}  // namespace
}  // namespace flexvo
