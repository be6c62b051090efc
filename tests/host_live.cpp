// The live camera source's pairing by timestamp and its bounded queues (vo/io/live_internal.h),
// without a camera or GStreamer: timestamps are made up, frames are tagged by their values.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "vo/io/live_internal.h"

namespace flexvo {
namespace {

using live_detail::FrameQueues;
using live_detail::pair_heads;
using live_detail::TimedFrame;

constexpr int64_t kMs = 1'000'000;

// A 1x1 frame whose pixel tells it apart (the camera and the frame's number).
TimedFrame frame(int64_t t_ns, int tag = 0) {
  return TimedFrame{cv::Mat(1, 1, CV_8UC1, cv::Scalar(tag)), t_ns};
}
int tag_of(const TimedFrame& f) { return f.image.at<uint8_t>(0, 0); }

std::vector<std::deque<TimedFrame>> queues_of(const std::vector<std::vector<int64_t>>& times_ms) {
  std::vector<std::deque<TimedFrame>> q(times_ms.size());
  for (size_t c = 0; c < times_ms.size(); ++c)
    for (int64_t t : times_ms[c]) q[c].push_back(frame(t * kMs));
  return q;
}

std::vector<int64_t> times_ms(const std::vector<TimedFrame>& bundle) {
  std::vector<int64_t> t;
  for (const auto& f : bundle) t.push_back(f.timestamp_ns / kMs);
  return t;
}

TEST(LivePairing, FramesWithinTheToleranceMakeOneBundle) {
  auto q = queues_of({{100, 133}, {104, 137}});
  std::vector<int64_t> unpaired;
  auto b = pair_heads(q, 5 * kMs, unpaired);
  ASSERT_TRUE(b);
  EXPECT_EQ(times_ms(*b), (std::vector<int64_t>{100, 104}));
  b = pair_heads(q, 5 * kMs, unpaired);
  ASSERT_TRUE(b);
  EXPECT_EQ(times_ms(*b), (std::vector<int64_t>{133, 137}));
  EXPECT_EQ(unpaired, (std::vector<int64_t>{0, 0}));
  EXPECT_FALSE(pair_heads(q, 5 * kMs, unpaired));
}

TEST(LivePairing, TheToleranceIsInclusive) {
  auto q = queues_of({{100}, {105}});
  std::vector<int64_t> unpaired;
  EXPECT_TRUE(pair_heads(q, 5 * kMs, unpaired));
  q = queues_of({{100}, {105}});
  EXPECT_FALSE(pair_heads(q, 5 * kMs - 1, unpaired));
  EXPECT_EQ(unpaired, (std::vector<int64_t>{1, 0}));  // 100 can never pair: 105 is camera 1's first
}

// Camera 1 lost a frame (133): camera 0's 133 has no partner and goes; the rest pairs.
TEST(LivePairing, AFrameOutsideTheToleranceIsDroppedAndCounted) {
  auto q = queues_of({{100, 133, 166, 200}, {101, 167, 199}});
  std::vector<int64_t> unpaired;
  std::vector<std::vector<int64_t>> bundles;
  while (auto b = pair_heads(q, 10 * kMs, unpaired)) bundles.push_back(times_ms(*b));
  EXPECT_EQ(bundles, (std::vector<std::vector<int64_t>>{{100, 101}, {166, 167}, {200, 199}}));
  EXPECT_EQ(unpaired, (std::vector<int64_t>{1, 0}));
}

// A head is only dropped once another camera proves it unpairable: an empty queue is waited for.
TEST(LivePairing, AnEmptyQueueWaitsButDoesNotSaveAnUnpairableFrame) {
  auto q = queues_of({{100}, {}, {150}});
  std::vector<int64_t> unpaired;
  EXPECT_FALSE(pair_heads(q, 10 * kMs, unpaired));
  EXPECT_EQ(unpaired, (std::vector<int64_t>{1, 0, 0}));  // 100 is 50 ms before camera 2's 150
  EXPECT_TRUE(q[0].empty());
  EXPECT_EQ(q[2].size(), 1u);
  q = queues_of({{100}, {}, {105}});
  EXPECT_FALSE(pair_heads(q, 10 * kMs, unpaired));
  EXPECT_EQ(q[0].size(), 1u);  // may still pair with camera 1's next frame
  q[1].push_back(frame(102 * kMs));
  auto b = pair_heads(q, 10 * kMs, unpaired);
  ASSERT_TRUE(b);
  EXPECT_EQ(times_ms(*b), (std::vector<int64_t>{100, 102, 105}));
}

// Cameras offset by 12 ms at 30 Hz: with the default tolerance (half the period) every frame
// pairs with its nearest partner; with 5 ms none does, and each frame is counted once.
TEST(LivePairing, OffsetCamerasPairWithinHalfAPeriod) {
  std::vector<std::vector<int64_t>> t(2);
  for (int k = 0; k < 10; ++k) {
    t[0].push_back(1000 + 33 * k);
    t[1].push_back(1012 + 33 * k);
  }
  auto q = queues_of(t);
  std::vector<int64_t> unpaired;
  int n = 0;
  while (auto b = pair_heads(q, 33 * kMs / 2, unpaired)) {
    EXPECT_EQ(times_ms(*b), (std::vector<int64_t>{1000 + 33 * n, 1012 + 33 * n}));
    ++n;
  }
  EXPECT_EQ(n, 10);
  EXPECT_EQ(unpaired, (std::vector<int64_t>{0, 0}));
  q = queues_of(t);
  while (pair_heads(q, 5 * kMs, unpaired)) ADD_FAILURE() << "paired beyond the tolerance";
  EXPECT_EQ(unpaired[0] + unpaired[1] + static_cast<int64_t>(q[0].size() + q[1].size()), 20);
}

// The odometry slower than the camera: the queue keeps the newest `capacity` frames and counts
// the rest; memory stays bounded whatever the camera delivers.
TEST(LiveQueues, AFullQueueDropsTheOldestFrame) {
  FrameQueues queues(1, 4, true);
  int dropped = 0;
  for (int k = 0; k < 10; ++k) dropped += queues.push(0, frame(k * 33 * kMs, k));
  EXPECT_EQ(dropped, 6);
  std::vector<TimedFrame> bundle;
  std::vector<int64_t> unpaired;
  std::vector<int> got;
  while (queues.next(std::chrono::milliseconds(0), 0, &bundle, &unpaired) ==
         FrameQueues::Next::kBundle)
    got.push_back(tag_of(bundle[0]));
  EXPECT_EQ(got, (std::vector<int>{6, 7, 8, 9}));
  EXPECT_EQ(queues.drain(), (std::vector<int64_t>{0}));
}

// Without dropping, a producer ahead of the consumer waits: every frame arrives, in order, and
// never more than `capacity` are held.
TEST(LiveQueues, WithoutDroppingAFullQueueMakesTheCameraWait) {
  FrameQueues queues(2, 2, false);
  std::atomic<int> pushed{0};
  auto producer = [&](size_t cam) {
    for (int k = 0; k < 20; ++k) {
      EXPECT_EQ(queues.push(cam, frame(k * 100 * kMs, k)), 0);
      ++pushed;
    }
    queues.end(cam);
  };
  std::thread p0(producer, 0), p1(producer, 1);
  std::vector<TimedFrame> bundle;
  std::vector<int64_t> unpaired;
  int k = 0;
  while (true) {
    const auto r = queues.next(std::chrono::milliseconds(1000), 0, &bundle, &unpaired);
    if (r != FrameQueues::Next::kBundle) {
      EXPECT_EQ(r, FrameQueues::Next::kEnded);
      break;
    }
    EXPECT_EQ(tag_of(bundle[0]), k);
    EXPECT_EQ(tag_of(bundle[1]), k);
    // Two cameras, at most 2 queued each, plus the one each may be pushing.
    EXPECT_LE(pushed.load() - 2 * (k + 1), 2 * 2 + 2);
    ++k;
  }
  p0.join();
  p1.join();
  EXPECT_EQ(k, 20);
  EXPECT_EQ(unpaired, (std::vector<int64_t>{0, 0}));
}

// stop() releases a capture thread waiting for room (no hang at exit) and ends the consumer.
TEST(LiveQueues, StopReleasesAWaitingCamera) {
  FrameQueues queues(1, 1, false);
  ASSERT_EQ(queues.push(0, frame(0)), 0);
  int second = 1;
  std::thread producer([&] { second = queues.push(0, frame(1)); });
  queues.stop();
  producer.join();
  EXPECT_EQ(second, -1);
  std::vector<TimedFrame> bundle;
  std::vector<int64_t> unpaired;
  EXPECT_EQ(queues.next(std::chrono::milliseconds(0), 0, &bundle, &unpaired),
            FrameQueues::Next::kEnded);
  EXPECT_EQ(queues.drain(), (std::vector<int64_t>{1}));
}

// A camera that ended ends the source once its queue is empty; until then, and for a camera
// that only is slow, next() times out instead.
TEST(LiveQueues, AnEndedCameraEndsTheSource) {
  FrameQueues queues(2, 4, true);
  queues.push(0, frame(0));
  queues.push(0, frame(100 * kMs));
  queues.push(1, frame(0));
  std::vector<TimedFrame> bundle;
  std::vector<int64_t> unpaired;
  const auto wait = std::chrono::milliseconds(20);
  EXPECT_EQ(queues.next(wait, kMs, &bundle, &unpaired), FrameQueues::Next::kBundle);
  EXPECT_EQ(queues.next(wait, kMs, &bundle, &unpaired), FrameQueues::Next::kTimeout);
  queues.end(1);
  EXPECT_EQ(queues.next(wait, kMs, &bundle, &unpaired), FrameQueues::Next::kEnded);
  EXPECT_EQ(queues.drain(), (std::vector<int64_t>{1, 0}));
}

}  // namespace
}  // namespace flexvo
