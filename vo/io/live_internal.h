// What the live camera source (vo/io/dataset_live.cpp) is built from, without OpenCV's videoio so
// that the tests reach it in every build: the pairing of frames across cameras by timestamp, and
// the bounded per-camera queues between the capture threads and the odometry.
#pragma once

#include <opencv2/core.hpp>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <vector>

namespace flexvo::live_detail {

struct TimedFrame {
  cv::Mat image;
  int64_t timestamp_ns = 0;
};

// One bundle from the heads of the cameras' queues (rig order; each camera's frames in
// increasing time): a head more than `tolerance_ns` before another camera's head can never find
// a partner there and is dropped, counted in unpaired[camera]; once every queue's head lies
// within the tolerance of the latest head, the heads are popped and returned. std::nullopt when
// a queue is empty after the drops this allows. `unpaired` is resized to the cameras and added to.
std::optional<std::vector<TimedFrame>> pair_heads(std::vector<std::deque<TimedFrame>>& queues,
                                                  int64_t tolerance_ns,
                                                  std::vector<int64_t>& unpaired);

// The cameras' frames between their capture threads and the odometry: at most `capacity` frames
// per camera. A push on a full queue drops that camera's oldest frame (drop_oldest) or waits for
// room (for a recorded source that must not lose frames); either way memory stays bounded.
// Thread-safe: one producer per camera, one consumer.
class FrameQueues {
 public:
  FrameQueues(size_t cameras, size_t capacity, bool drop_oldest);

  // Adds camera `cam`'s frame; returns the frames dropped to make room (0 or 1). Without
  // drop_oldest it waits for room, and gives up on stop(): -1, the frame not added.
  int push(size_t cam, TimedFrame frame);
  // Camera `cam` gives no more frames (it ended, or failed).
  void end(size_t cam);
  // Wakes every waiting push() and next() for good (the source closes).
  void stop();

  enum class Next { kBundle, kEnded, kTimeout };
  // Pairs what is queued (pair_heads); waits up to `wait` for the frames a bundle needs. kEnded:
  // a camera ended with nothing left to pair, or stop() was called.
  Next next(std::chrono::milliseconds wait, int64_t tolerance_ns, std::vector<TimedFrame>* bundle,
            std::vector<int64_t>* unpaired);
  // Removes every queued frame; returns how many per camera.
  std::vector<int64_t> drain();

  size_t capacity() const { return capacity_; }

 private:
  const size_t capacity_;
  const bool drop_oldest_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::deque<TimedFrame>> queues_;
  std::vector<bool> ended_;
  bool stopped_ = false;
};

}  // namespace flexvo::live_detail
