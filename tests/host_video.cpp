// The video reader (vo/io/dataset_video.cpp) on small lossless videos written in the test: exact
// frames and timestamps, seeking both ways, and bad input, each refused with a message naming
// the file.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/core.hpp>

#include "support/test_support.h"
#include "support/video_writer.h"
#include "vo/io/dataset.h"
#include "vo/io/dataset_internal.h"

namespace flexvo {
namespace {

namespace fs = std::filesystem;

// The one check that needs no video: a timestamp that repeats or goes backwards.
TEST(VideoDataset, TimestampsMustIncrease) {
  FLEXVO_EXPECT_ERROR(dataset_detail::check_video_times({0, 100'000'000, 100'000'000}, "a.mkv"),
                      "a.mkv: frame 2 at 0.100000000 s does not come after frame 1 at "
                      "0.100000000 s (expected increasing timestamps; --fps numbers the frames "
                      "instead)");
  FLEXVO_EXPECT_ERROR(dataset_detail::check_video_times({0, 200'000'000, 100'000'000}, "b.mkv"),
                      "b.mkv: frame 2 at 0.100000000 s does not come after frame 1 at "
                      "0.200000000 s (expected increasing timestamps; --fps numbers the frames "
                      "instead)");
  FLEXVO_EXPECT_ERROR(dataset_detail::check_video_times({0, 1}, "c.mkv"), "(no error)");
}

#ifndef FLEXVO_HAVE_VIDEOIO

TEST(VideoDataset, BuiltWithoutVideoInputSaysSo) {
  EXPECT_FALSE(video_input_available());
  FLEXVO_EXPECT_ERROR(open_video({"a.mkv", "b.mkv"}, test::parallel_stereo_rig(64, 48, 50, 0.1)),
                      "flexvo was built without video input (OpenCV videoio not found)");
}

#else

// Frames no codec could predict from each other: noise, different per camera and frame.
std::vector<cv::Mat> noise_frames(int count, int width, int height, int seed) {
  cv::RNG rng(seed);
  std::vector<cv::Mat> frames;
  for (int i = 0; i < count; ++i) {
    cv::Mat m(height, width, CV_8UC1);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    frames.push_back(m);
  }
  return frames;
}

class VideoDatasetFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir(
        "host_video_" +
        std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  }
  // camK.mkv: `count` noise frames of width x height at fps (seed per camera).
  fs::path write(int cam, int count, int width, int height, double fps) {
    frames_.resize(std::max<size_t>(frames_.size(), cam + 1));
    frames_[cam] = noise_frames(count, width, height, 17 + cam);
    const fs::path p = dir_ / ("cam" + std::to_string(cam) + ".mkv");
    EXPECT_TRUE(test::write_lossless_video(p, frames_[cam], fps));
    return p;
  }

  fs::path dir_;
  std::vector<std::vector<cv::Mat>> frames_;  // [camera][frame]
  const Rig rig_ = test::parallel_stereo_rig(64, 48, 50, 0.1);
};

TEST_F(VideoDatasetFiles, FramesAndTimestampsAreExactInAnyOrder) {
  EXPECT_TRUE(video_input_available());
  const std::vector<fs::path> videos = {write(0, 6, 64, 48, 10), write(1, 6, 64, 48, 10)};
  std::vector<std::string> warnings;
  VideoOptions o;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  const auto ds = open_video(videos, rig_, o);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(ds->format(), DatasetFormat::kVideo);
  EXPECT_EQ(ds->root(), videos[0]);
  EXPECT_FALSE(ds->has_gt_poses());
  ASSERT_EQ(ds->size(), 6u);
  // The container's timestamps: Matroska stores milliseconds, 10 fps is 100 ms a frame.
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(ds->timestamp_ns(i), int64_t(i) * 100'000'000) << i;
  // Forwards with a gap, backwards (the files reopen), again the same frame.
  for (size_t i : {0, 1, 4, 5, 2, 2, 0}) {
    const FrameBundle b = ds->frame(i);
    EXPECT_EQ(b.index, static_cast<int>(i));
    EXPECT_EQ(b.timestamp_ns, ds->timestamp_ns(i));
    ASSERT_EQ(b.images.size(), 2u);
    for (int c = 0; c < 2; ++c) {
      ASSERT_EQ(b.images[c].type(), CV_8UC1);
      EXPECT_EQ(cv::norm(b.images[c], frames_[c][i], cv::NORM_INF), 0)
          << "frame " << i << " cam " << c;
    }
  }
  // --fps numbers the frames instead: frame i at i / F s, as `flexvo synth` writes times.txt.
  o.fps = 3;
  const auto at_fps = open_video(videos, rig_, o);
  EXPECT_EQ(at_fps->timestamp_ns(1), 333'333'333);
  EXPECT_EQ(at_fps->timestamp_ns(5), 1'666'666'667);
}

TEST_F(VideoDatasetFiles, CamerasWhoseTimestampsDisagreeAreSaidOnce) {
  const std::vector<fs::path> videos = {write(0, 4, 64, 48, 10), write(1, 4, 64, 48, 20)};
  std::vector<std::string> warnings;
  VideoOptions o;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  const auto ds = open_video(videos, rig_, o);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], videos[1].string() + ": 3 of 4 frames differ from " + videos[0].string() +
                             " by more than 1 ms in time (first: frame 1, 0.050000000 s against "
                             "0.100000000 s); frames are paired by index, at camera 0's "
                             "timestamps");
  EXPECT_EQ(ds->timestamp_ns(3), 300'000'000);
}

TEST_F(VideoDatasetFiles, BadInputNamesTheFile) {
  const fs::path left = write(0, 6, 64, 48, 10);
  const fs::path missing = dir_ / "missing.mkv";
  FLEXVO_EXPECT_ERROR(open_video({left, missing}, rig_),
                      missing.string() + ": video file not found");
  const fs::path text = dir_ / "notes.mkv";
  std::ofstream(text) << "not a video\n";
  FLEXVO_EXPECT_ERROR(open_video({left, text}, rig_),
                      text.string() +
                          ": cannot read video (not a video, or a container or codec "
                          "this OpenCV and FFmpeg do not read)");
  const fs::path empty = dir_ / "empty.mkv";
  std::ofstream{empty};
  FLEXVO_EXPECT_ERROR(open_video({empty, left}, rig_),
                      empty.string() +
                          ": cannot read video (not a video, or a container or codec "
                          "this OpenCV and FFmpeg do not read)");
  VideoOptions o;
  o.rig_source = "rig.yaml";
  FLEXVO_EXPECT_ERROR(open_video({left}, rig_, o),
                      "rig.yaml: has 2 camera(s) but 1 video file(s) were given (expected one per "
                      "camera, in rig order)");
  const fs::path short_right = write(1, 5, 64, 48, 10);
  FLEXVO_EXPECT_ERROR(open_video({left, short_right}, rig_),
                      short_right.string() + ": has 5 frames but " + left.string() +
                          " has 6 (expected the same number in every camera's video, paired in "
                          "lockstep)");
  const fs::path narrow = write(1, 6, 62, 48, 10);
  FLEXVO_EXPECT_ERROR(
      open_video({left, narrow}, rig_),
      narrow.string() + ": frame 0 is 62x48 but the calibration of cam1 says 64x48");
}

#endif

}  // namespace
}  // namespace flexvo
