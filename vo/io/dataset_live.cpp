// The live camera source: one OpenCV VideoCapture per camera (V4L2 device or GStreamer pipeline;
// in the capture module, capture_internal.h),
// each read by a capture thread of its own into a bounded queue, frames paired across cameras by
// timestamp (live_internal.h). Built without videoio, open_cameras refuses.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

#include "runtime/error.h"
#include "vo/io/capture_internal.h"
#include "vo/io/dataset_internal.h"
#include "vo/io/live_internal.h"

namespace fs = std::filesystem;

namespace flexvo {

const char* camera_backend_name(CameraSource::Kind kind) {
  return kind == CameraSource::Kind::kV4l2 ? "V4L2" : "GStreamer";
}

#ifndef FLEXVO_HAVE_VIDEOIO

bool camera_backend_available(CameraSource::Kind) { return false; }

std::unique_ptr<Dataset> open_cameras(const std::vector<CameraSource>&, const Rig&,
                                      const LiveOptions&) {
  throw Error("flexvo was built without video input (OpenCV videoio not found)");
}

#else

namespace {

using live_detail::FrameQueues;
using live_detail::TimedFrame;

capture::Api api(CameraSource::Kind kind) {
  return kind == CameraSource::Kind::kV4l2 ? capture::Api::kV4l2 : capture::Api::kGstreamer;
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// "0" -> /dev/video0; anything else is a device path.
bool is_index(const std::string& spec) {
  return !spec.empty() && spec.size() < 6 &&
         spec.find_first_not_of("0123456789") == std::string::npos;
}

struct OpenedCamera {
  std::unique_ptr<capture::Capture> cap;
  double fps = 0;  // as the capture reports it; 0: unknown
};

OpenedCamera open_camera(const CameraSource& src, const CameraCalibration& calib) {
  OpenedCamera o;
  if (!camera_backend_available(src.kind)) {
    throw Error(src.name + ": this OpenCV has no " + camera_backend_name(src.kind) +
                " video backend (cv::videoio_registry does not list it)");
  }
  o.cap = capture::create();
  if (src.kind == CameraSource::Kind::kV4l2) {
    const std::string device = is_index(src.spec) ? "/dev/video" + src.spec : src.spec;
    std::error_code ec;
    if (!fs::exists(device, ec)) throw Error(src.name + ": " + device + ": no such V4L2 device");
    // A failure is reported below: OpenCV's own text says less than the device.
    if (is_index(src.spec))
      o.cap->open_index(std::stoi(src.spec), capture::Api::kV4l2);
    else
      o.cap->open_file(device, capture::Api::kV4l2);
    // Ask for the calibrated size; what the device gives instead is checked below.
    if (o.cap->opened()) {
      o.cap->set(capture::Prop::kFrameWidth, calib.width);
      o.cap->set(capture::Prop::kFrameHeight, calib.height);
    }
    if (!o.cap->opened()) {
      throw Error(src.name + ": cannot open " + device +
                  " as a V4L2 camera (not a capture device, busy, or no permission)");
    }
  } else {
    o.cap->open_file(src.spec, capture::Api::kGstreamer);  // as above
    if (!o.cap->opened()) {
      throw Error(src.name + ": cannot open the GStreamer pipeline '" + src.spec +
                  "' (an element, property or caps GStreamer does not know, or no appsink at "
                  "its end; OpenCV's warning above tells which)");
    }
  }
  const int w = static_cast<int>(o.cap->get(capture::Prop::kFrameWidth));
  const int h = static_cast<int>(o.cap->get(capture::Prop::kFrameHeight));
  if (w > 0 && h > 0 && (w != calib.width || h != calib.height)) {
    throw Error(src.name + ": frames are " + size_text(w, h) + " but the calibration of " +
                calib.name + " says " + size_text(calib.width, calib.height));
  }
  const double fps = o.cap->get(capture::Prop::kFps);
  o.fps = std::isfinite(fps) && fps > 0 ? fps : 0;
  return o;
}

// What the capture threads and the reader share; a capture thread that outlives the reader
// (a grab() that does not return, see ~LiveDataset) keeps it alive.
struct Shared {
  Shared(size_t cameras, const LiveOptions& o)
      : queues(cameras, o.queue_frames, o.drop_when_full), captured(cameras), queue_full(cameras) {}
  FrameQueues queues;
  std::atomic<bool> stop{false};
  std::vector<std::atomic<int64_t>> captured, queue_full;
  std::mutex error_mutex;
  std::string error;  // the first capture failure
};

void capture_loop(const std::shared_ptr<Shared>& s, size_t cam, capture::Capture& cap,
                  const CameraSource& src, const CameraCalibration& calib, double fps) {
  auto fail = [&](const std::string& what) {
    std::lock_guard lock(s->error_mutex);
    if (s->error.empty()) s->error = src.name + ": " + what;
  };
  const bool v4l2 = src.kind == CameraSource::Kind::kV4l2;
  for (int64_t k = 0; !s->stop; ++k) {
    const bool grabbed = cap.grab();  // false also for a device gone: the camera has ended
    if (!grabbed || s->stop) break;
    const int64_t grabbed_ns = steady_now_ns();
    int64_t t = grabbed_ns;
    if (fps > 0) {
      t = std::llround(static_cast<double>(k) * 1e9 / fps);
    } else if (v4l2) {
      // The driver's timestamp where it gives one on the steady clock's timeline (V4L2's
      // CLOCK_MONOTONIC); a driver with another clock would not pair with the other cameras.
      const double ms = cap.get(capture::Prop::kPosMsec);
      const int64_t driver_ns = std::isfinite(ms) ? std::llround(ms * 1e6) : 0;
      if (driver_ns > 0 && std::llabs(driver_ns - grabbed_ns) < 1'000'000'000) t = driver_ns;
    }
    cv::Mat img;
    const bool retrieved = cap.retrieve(img) && !img.empty();
    if (!retrieved) {
      fail("cannot decode frame " + std::to_string(k));
      break;
    }
    cv::Mat gray = dataset_detail::to_gray8(img);
    if (gray.empty()) {
      fail("frame " + std::to_string(k) +
           ": unsupported pixel type (expected 8-bit grey or colour)");
      break;
    }
    if (gray.cols != calib.width || gray.rows != calib.height) {
      fail("frame " + std::to_string(k) + " is " + size_text(gray.cols, gray.rows) +
           " but the calibration of " + calib.name + " says " +
           size_text(calib.width, calib.height));
      break;
    }
    // The capture reuses its buffer for the next frame.
    if (gray.data == img.data) gray = gray.clone();
    const int dropped = s->queues.push(cam, TimedFrame{std::move(gray), t});
    if (dropped < 0) break;  // stopped while waiting for room
    ++s->captured[cam];
    s->queue_full[cam] += dropped;
  }
  s->queues.end(cam);
}

class LiveDataset final : public Dataset {
 public:
  LiveDataset(const std::vector<CameraSource>& sources, const Rig& rig, const LiveOptions& options)
      : sources_(sources), rig_(rig), options_(options) {
    if (sources_.size() != static_cast<size_t>(rig_.num_cameras())) {
      throw Error(options.rig_source + ": has " + std::to_string(rig_.num_cameras()) +
                  " camera(s) but " + std::to_string(sources_.size()) +
                  " camera source(s) were given (expected one per camera, in rig order)");
    }
    if (options.queue_frames < 1) throw Error("queue_frames: expected at least 1 frame");
    if (!(options.fps >= 0) || !std::isfinite(options.fps))
      throw Error("fps: expected frames per second > 0 (or 0: the capture's timestamps)");
    int gstreamer = 0;
    for (auto& s : sources_) {
      if (s.kind == CameraSource::Kind::kGstreamer) ++gstreamer;
      if (s.name.empty())
        s.name = s.kind == CameraSource::Kind::kV4l2
                     ? "camera " + s.spec
                     : "GStreamer pipeline " + std::to_string(gstreamer);
    }
    root_ = sources_.front().name;
    double slowest = 0;
    for (size_t c = 0; c < sources_.size(); ++c) {
      OpenedCamera o = open_camera(sources_[c], rig_.cameras[c]);
      if (o.fps > 0) slowest = slowest > 0 ? std::min(slowest, o.fps) : o.fps;
      caps_.push_back(std::move(o.cap));
    }
    if (options.sync_tolerance_ns >= 0) {
      tolerance_ns_ = options.sync_tolerance_ns;
    } else {
      const double rate = options.fps > 0 ? options.fps : slowest > 0 ? slowest : 30.0;
      tolerance_ns_ = std::llround(0.5e9 / rate);
    }
    shared_ = std::make_shared<Shared>(sources_.size(), options_);
    reported_.queue_full.assign(sources_.size(), 0);
    reported_.unpaired.assign(sources_.size(), 0);
  }

  ~LiveDataset() override { close(); }

  DatasetFormat format() const override { return DatasetFormat::kLive; }
  const fs::path& root() const override { return root_; }
  const Rig& rig() const override { return rig_; }
  size_t size() const override { return 0; }
  int64_t timestamp_ns(size_t) const override {
    throw Error(root_.string() + ": a live source has no timestamps by index");
  }
  FrameBundle frame(size_t) const override {
    throw Error(root_.string() + ": a live source has no frames by index (read them with next())");
  }
  bool is_live() const override { return true; }
  int64_t tolerance_ns() const { return tolerance_ns_; }

  std::optional<FrameBundle> next(FrameDrops* drops, const std::function<bool()>& stop) override {
    if (closed_) return std::nullopt;
    start();
    std::vector<TimedFrame> frames;
    std::vector<int64_t> unpaired(sources_.size(), 0);
    bool got = false;
    while (!got) {
      if (stop && stop()) break;
      const auto r =
          shared_->queues.next(std::chrono::milliseconds(50), tolerance_ns_, &frames, &unpaired);
      if (r == FrameQueues::Next::kEnded) break;
      got = r == FrameQueues::Next::kBundle;
    }
    FrameDrops since;
    for (size_t c = 0; c < sources_.size(); ++c) {
      const int64_t qf = shared_->queue_full[c];
      since.queue_full.push_back(qf - reported_.queue_full[c]);
      since.unpaired.push_back(unpaired[c]);
    }
    reported_.add(since);
    if (drops) *drops = since;
    if (!got) {
      close();
      std::lock_guard lock(shared_->error_mutex);
      if (!shared_->error.empty()) throw Error(shared_->error);
      return std::nullopt;
    }
    FrameBundle b;
    b.index = static_cast<int>(count_++);
    b.timestamp_ns = frames.front().timestamp_ns;
    for (auto& f : frames) b.images.push_back(std::move(f.image));
    return b;
  }

  FrameDrops drops_total() const override {
    FrameDrops d = reported_;
    for (size_t c = 0; c < sources_.size(); ++c) {
      d.queue_full[c] = shared_->queue_full[c];
      d.unpaired[c] += leftover_.empty() ? 0 : leftover_[c];
    }
    return d;
  }
  std::vector<int64_t> frames_captured() const override {
    std::vector<int64_t> n;
    for (const auto& v : shared_->captured) n.push_back(v);
    return n;
  }

  // Stops the capture threads and counts what they left queued as unpaired. A thread still in
  // a grab() that does not return within the grace period (a live pipeline that stalled) is
  // left to end on its own: it holds the shared state, and the process must not hang on it.
  void close() override {
    if (closed_) return;
    closed_ = true;
    shared_->stop = true;
    shared_->queues.stop();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    for (size_t c = 0; c < threads_.size(); ++c) {
      if (done_[c].wait_until(deadline) == std::future_status::ready)
        threads_[c].join();
      else
        threads_[c].detach();
    }
    leftover_ = shared_->queues.drain();
  }

 private:
  void start() {
    if (!threads_.empty()) return;
    for (size_t c = 0; c < sources_.size(); ++c) {
      std::promise<void> done;
      done_.push_back(done.get_future());
      threads_.emplace_back([s = shared_, c, cap = std::move(caps_[c]), src = sources_[c],
                             calib = rig_.cameras[c], fps = options_.fps,
                             done = std::move(done)]() mutable {
        capture_loop(s, c, *cap, src, calib, fps);
        cap.reset();  // closes the device or pipeline in this thread, before saying done
        done.set_value();
      });
    }
  }

  std::vector<CameraSource> sources_;
  Rig rig_;
  LiveOptions options_;
  fs::path root_;
  std::vector<std::unique_ptr<capture::Capture>> caps_;  // until the threads take them
  int64_t tolerance_ns_ = 0;
  std::shared_ptr<Shared> shared_;
  std::vector<std::thread> threads_;
  std::vector<std::future<void>> done_;
  FrameDrops reported_;            // given out by next() so far
  std::vector<int64_t> leftover_;  // queued when the source closed
  size_t count_ = 0;
  bool closed_ = false;
};

}  // namespace

bool camera_backend_available(CameraSource::Kind kind) {
  return capture::has_backend(api(kind));
}

std::unique_ptr<Dataset> open_cameras(const std::vector<CameraSource>& cameras, const Rig& rig,
                                      const LiveOptions& options) {
  return std::make_unique<LiveDataset>(cameras, rig, options);
}

#endif

}  // namespace flexvo
