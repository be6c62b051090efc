// The pairing by timestamp and the bounded frame queues of the live camera source
// (live_internal.h).
#include "vo/io/live_internal.h"

#include <algorithm>

namespace flexvo::live_detail {

std::optional<std::vector<TimedFrame>> pair_heads(std::vector<std::deque<TimedFrame>>& queues,
                                                  int64_t tolerance_ns,
                                                  std::vector<int64_t>& unpaired) {
  unpaired.resize(queues.size(), 0);
  while (true) {
    std::optional<int64_t> latest;
    for (const auto& q : queues)
      if (!q.empty() && (!latest || q.front().timestamp_ns > *latest))
        latest = q.front().timestamp_ns;
    if (!latest) return std::nullopt;
    // A head this far before another camera's head: that camera's later frames are later still.
    bool dropped = false;
    for (size_t c = 0; c < queues.size(); ++c) {
      if (!queues[c].empty() && queues[c].front().timestamp_ns < *latest - tolerance_ns) {
        queues[c].pop_front();
        ++unpaired[c];
        dropped = true;
      }
    }
    if (dropped) continue;
    for (const auto& q : queues)
      if (q.empty()) return std::nullopt;
    std::vector<TimedFrame> bundle;
    for (auto& q : queues) {
      bundle.push_back(std::move(q.front()));
      q.pop_front();
    }
    return bundle;
  }
}

FrameQueues::FrameQueues(size_t cameras, size_t capacity, bool drop_oldest)
    : capacity_(std::max<size_t>(1, capacity)),
      drop_oldest_(drop_oldest),
      queues_(cameras),
      ended_(cameras, false) {}

int FrameQueues::push(size_t cam, TimedFrame frame) {
  std::unique_lock lock(mutex_);
  int dropped = 0;
  auto& q = queues_.at(cam);
  if (q.size() >= capacity_) {
    if (drop_oldest_) {
      q.pop_front();
      dropped = 1;
    } else {
      changed_.wait(lock, [&] { return stopped_ || q.size() < capacity_; });
      if (stopped_) return -1;
    }
  }
  q.push_back(std::move(frame));
  lock.unlock();
  changed_.notify_all();
  return dropped;
}

void FrameQueues::end(size_t cam) {
  {
    std::lock_guard lock(mutex_);
    ended_.at(cam) = true;
  }
  changed_.notify_all();
}

void FrameQueues::stop() {
  {
    std::lock_guard lock(mutex_);
    stopped_ = true;
  }
  changed_.notify_all();
}

FrameQueues::Next FrameQueues::next(std::chrono::milliseconds wait, int64_t tolerance_ns,
                                    std::vector<TimedFrame>* bundle,
                                    std::vector<int64_t>* unpaired) {
  std::unique_lock lock(mutex_);
  const auto deadline = std::chrono::steady_clock::now() + wait;
  while (true) {
    if (stopped_) return Next::kEnded;
    if (auto b = pair_heads(queues_, tolerance_ns, *unpaired)) {
      *bundle = std::move(*b);
      lock.unlock();
      changed_.notify_all();  // room for a waiting push()
      return Next::kBundle;
    }
    // A camera that ended with an empty queue completes no further bundle.
    for (size_t c = 0; c < queues_.size(); ++c)
      if (ended_[c] && queues_[c].empty()) return Next::kEnded;
    if (std::chrono::steady_clock::now() >= deadline) return Next::kTimeout;
    changed_.notify_all();  // the drops above made room too
    changed_.wait_until(lock, deadline);
  }
}

std::vector<int64_t> FrameQueues::drain() {
  std::vector<int64_t> left;
  {
    std::lock_guard lock(mutex_);
    for (auto& q : queues_) {
      left.push_back(static_cast<int64_t>(q.size()));
      q.clear();
    }
  }
  changed_.notify_all();
  return left;
}

}  // namespace flexvo::live_detail
