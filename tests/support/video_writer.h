// Test input for the video reader: lossless videos written with OpenCV's VideoWriter (FFV1 in
// Matroska, PNG-in-Matroska where FFV1 is missing), checked to read back bit-exact. Header-only:
// only the test binaries that define FLEXVO_HAVE_VIDEOIO (tests/CMakeLists.txt) link videoio.
#pragma once

#ifdef FLEXVO_HAVE_VIDEOIO

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

namespace flexvo::test {

// Writes 8-bit grey `frames` (even width and height: FFmpeg's writer in OpenCV rounds odd sizes
// down) to `path` at `fps`, FFV1 or else PNG, and reads them back to check that every pixel
// survived. Fails the test (and returns false) otherwise.
inline bool write_lossless_video(const std::filesystem::path& path,
                                 const std::vector<cv::Mat>& frames, double fps) {
  if (frames.empty()) {
    ADD_FAILURE() << path << ": no frames to write";
    return false;
  }
  const cv::Size size = frames.front().size();
  bool written = false;
  for (const char* codec : {"FFV1", "MPNG"}) {
    cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG,
                           cv::VideoWriter::fourcc(codec[0], codec[1], codec[2], codec[3]), fps,
                           size, /*isColor=*/false);
    if (!writer.isOpened()) continue;
    for (const cv::Mat& f : frames) writer.write(f);
    written = true;
    break;
  }
  if (!written) {
    ADD_FAILURE() << path << ": OpenCV's VideoWriter opens neither FFV1 nor PNG in Matroska";
    return false;
  }
  cv::VideoCapture reader(path.string(), cv::CAP_FFMPEG);
  for (size_t i = 0; i < frames.size(); ++i) {
    cv::Mat back, gray;
    if (!reader.read(back)) {
      ADD_FAILURE() << path << ": frame " << i << " does not read back";
      return false;
    }
    if (back.channels() == 3)
      cv::cvtColor(back, gray, cv::COLOR_BGR2GRAY);
    else
      gray = back;
    if (gray.size() != size || cv::norm(gray, frames[i], cv::NORM_INF) != 0) {
      ADD_FAILURE() << path << ": frame " << i << " does not read back bit-exact";
      return false;
    }
  }
  return true;
}

// camK.mkv in `out_dir` from image_K/NNNNNN.png of a KITTI-style (synthetic) sequence of
// `frames` frames, for each of `cameras` cameras; the paths, in camera order.
inline std::vector<std::filesystem::path> videos_from_sequence(
    const std::filesystem::path& seq, int cameras, int frames, double fps,
    const std::filesystem::path& out_dir) {
  std::vector<std::filesystem::path> paths;
  for (int c = 0; c < cameras; ++c) {
    std::vector<cv::Mat> images;
    for (int i = 0; i < frames; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%06d.png", i);
      images.push_back(
          cv::imread((seq / ("image_" + std::to_string(c)) / name).string(), cv::IMREAD_GRAYSCALE));
    }
    paths.push_back(out_dir / ("cam" + std::to_string(c) + ".mkv"));
    write_lossless_video(paths.back(), images, fps);
  }
  return paths;
}

}  // namespace flexvo::test

#endif
