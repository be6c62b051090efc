// Reader of video files, one per camera (OpenCV's VideoCapture, in the capture module:
// capture_internal.h): frames paired in lockstep, timestamps from the container or from a frame
// rate. Built without videoio, open_video refuses.
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>

#include "runtime/error.h"
#include "vo/io/capture_internal.h"
#include "vo/io/dataset_internal.h"
#include "vo/io/trajectory_io.h"

namespace fs = std::filesystem;

namespace flexvo {

void dataset_detail::check_video_times(const std::vector<int64_t>& t, const fs::path& video) {
  for (size_t i = 1; i < t.size(); ++i) {
    if (t[i] <= t[i - 1]) {
      throw Error(video.string() + ": frame " + std::to_string(i) + " at " + format_seconds(t[i]) +
                  " s does not come after frame " + std::to_string(i - 1) + " at " +
                  format_seconds(t[i - 1]) +
                  " s (expected increasing timestamps; --fps numbers the frames instead)");
    }
  }
}

#ifndef FLEXVO_HAVE_VIDEOIO

bool video_input_available() { return false; }

std::unique_ptr<Dataset> open_video(const std::vector<fs::path>&, const Rig&, const VideoOptions&) {
  throw Error("flexvo was built without video input (OpenCV videoio not found)");
}

#else

namespace {

using dataset_detail::require_file;
using dataset_detail::to_gray8;

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// FFmpeg where this OpenCV has it, so that every file goes through the same demuxer whatever
// OpenCV's order of backends (Debian's also has GStreamer); any other backend otherwise.
capture::Api backend() {
  return capture::has_backend(capture::Api::kFfmpeg) ? capture::Api::kFfmpeg : capture::Api::kAny;
}

std::unique_ptr<capture::Capture> open_capture(const fs::path& path) {
  auto cap = capture::create();
  // A failure is reported as unreadable: OpenCV's own text says less than the path.
  if (!cap->open_file(path.string(), backend()) || !cap->opened()) {
    throw Error(path.string() +
                ": cannot read video (not a video, or a container or codec this OpenCV and "
                "FFmpeg do not read)");
  }
  return cap;
}

class VideoDataset final : public Dataset {
 public:
  VideoDataset(const std::vector<fs::path>& videos, const Rig& rig, const VideoOptions& options)
      : videos_(videos), rig_(rig) {
    std::function<void(const std::string&)> warn = options.warn;
    if (!warn) warn = [](const std::string& m) { std::cerr << "warning: " << m << "\n"; };
    if (videos_.size() != static_cast<size_t>(rig_.num_cameras())) {
      throw Error(options.rig_source + ": has " + std::to_string(rig_.num_cameras()) +
                  " camera(s) but " + std::to_string(videos_.size()) +
                  " video file(s) were given (expected one per camera, in rig order)");
    }
    if (!(options.fps >= 0) || !std::isfinite(options.fps))
      throw Error("fps: expected frames per second > 0 (or 0: the container's timestamps)");
    for (const auto& v : videos_) require_file(v, "video file");
    // One pass over every file: exact frame counts and timestamps, and the first frame's size.
    std::vector<std::vector<int64_t>> times(videos_.size());
    for (size_t c = 0; c < videos_.size(); ++c) {
      times[c] = scan(static_cast<int>(c));
      if (times[c].size() != times[0].size()) {
        throw Error(videos_[c].string() + ": has " + std::to_string(times[c].size()) +
                    " frames but " + videos_[0].string() + " has " +
                    std::to_string(times[0].size()) +
                    " (expected the same number in every camera's video, paired in lockstep)");
      }
    }
    if (options.fps > 0) {
      for (size_t i = 0; i < times[0].size(); ++i)
        times_.push_back(std::llround(static_cast<double>(i) * 1e9 / options.fps));
      return;
    }
    for (size_t c = 0; c < videos_.size(); ++c)
      dataset_detail::check_video_times(times[c], videos_[c]);
    // Frames are paired by index; a camera whose timestamps disagree is said once.
    for (size_t c = 1; c < videos_.size(); ++c) {
      size_t differ = 0, first = 0;
      for (size_t i = 0; i < times[c].size(); ++i) {
        if (std::llabs(times[c][i] - times[0][i]) <= kPairingToleranceNs) continue;
        if (differ++ == 0) first = i;
      }
      if (differ > 0) {
        warn(videos_[c].string() + ": " + std::to_string(differ) + " of " +
             std::to_string(times[c].size()) + " frames differ from " + videos_[0].string() +
             " by more than 1 ms in time (first: frame " + std::to_string(first) + ", " +
             format_seconds(times[c][first]) + " s against " + format_seconds(times[0][first]) +
             " s); frames are paired by index, at camera 0's timestamps");
      }
    }
    times_ = std::move(times[0]);
  }

  DatasetFormat format() const override { return DatasetFormat::kVideo; }
  const fs::path& root() const override { return videos_.front(); }
  const Rig& rig() const override { return rig_; }
  size_t size() const override { return times_.size(); }
  int64_t timestamp_ns(size_t i) const override { return times_.at(i); }

  // Sequential decoding with one cursor for all files (the captures always stand at the same
  // frame): going forwards skips frames by grab(), going backwards reopens the files.
  FrameBundle frame(size_t i) const override {
    if (i >= times_.size()) {
      throw Error(videos_.front().string() + ": frame " + std::to_string(i) + " requested of " +
                  std::to_string(times_.size()));
    }
    if (caps_.empty() || i < next_) {
      caps_.clear();
      for (const auto& v : videos_) caps_.push_back(open_capture(v));
      next_ = 0;
    }
    for (; next_ < i; ++next_) {
      for (size_t c = 0; c < caps_.size(); ++c)
        if (!caps_[c]->grab()) throw changed(c, next_);
    }
    FrameBundle b;
    b.timestamp_ns = times_[i];
    b.index = static_cast<int>(i);
    for (size_t c = 0; c < caps_.size(); ++c) {
      cv::Mat img;
      if (!caps_[c]->grab() || !caps_[c]->retrieve(img)) throw changed(c, i);
      b.images.push_back(checked_gray(img, static_cast<int>(c), i));
    }
    next_ = i + 1;
    return b;
  }

 private:
  // Container timestamps of cameras within this much of each other pair without a warning
  // (Matroska stores milliseconds).
  static constexpr int64_t kPairingToleranceNs = 1'000'000;

  std::vector<int64_t> scan(int cam) const {
    const auto cap = open_capture(videos_[cam]);
    std::vector<int64_t> t;
    while (cap->grab()) {
      if (t.empty()) {
        cv::Mat img;
        if (!cap->retrieve(img)) break;
        checked_gray(img, cam, 0);
      }
      t.push_back(std::llround(cap->get(capture::Prop::kPosMsec) * 1e6));
    }
    if (t.empty())
      throw Error(videos_[cam].string() + ": cannot read video (no frame could be decoded)");
    return t;
  }

  cv::Mat checked_gray(const cv::Mat& img, int cam, size_t i) const {
    const CameraCalibration& calib = rig_.cameras[cam];
    cv::Mat gray = to_gray8(img);
    if (gray.empty()) {
      throw Error(videos_[cam].string() + ": frame " + std::to_string(i) +
                  ": unsupported pixel type (expected 8-bit grey or colour)");
    }
    if (gray.cols != calib.width || gray.rows != calib.height) {
      throw Error(videos_[cam].string() + ": frame " + std::to_string(i) + " is " +
                  size_text(gray.cols, gray.rows) + " but the calibration of " + calib.name +
                  " says " + size_text(calib.width, calib.height));
    }
    return gray;
  }

  Error changed(size_t cam, size_t i) const {
    return Error(videos_[cam].string() + ": cannot decode frame " + std::to_string(i) + " of " +
                 std::to_string(times_.size()) +
                 " (the file changed or is damaged since it was opened)");
  }

  std::vector<fs::path> videos_;
  Rig rig_;
  std::vector<int64_t> times_;
  // The decoding cursor: frame(i) is const for the caller, and the reader is used from one
  // thread like the rest of a run.
  mutable std::vector<std::unique_ptr<capture::Capture>> caps_;
  mutable size_t next_ = 0;
};

}  // namespace

bool video_input_available() { return true; }

std::unique_ptr<Dataset> open_video(const std::vector<fs::path>& videos, const Rig& rig,
                                    const VideoOptions& options) {
  return std::make_unique<VideoDataset>(videos, rig, options);
}

#endif

}  // namespace flexvo
