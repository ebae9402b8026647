// Output buffers for nodes that emit a cv::Mat per firing. An emitted value is shared
// downstream and immutable, so a buffer is handed out again only once no packet holds it
// (its refcount is back to the pool's own reference). In steady state nothing allocates.
// A hiccup downstream (queues filling while a consumer stalls) makes the pool grow; what
// the last kWindow acquisitions never needed at once, less one spare, is given back, so a
// long run's pools return to their working set (issue 11's soak counted such growth as
// held memory). The spare and the long window keep the pool from dropping a buffer one
// window and allocating it again the next as the number in flight wavers by one: a VGA
// buffer taken fresh from the system costs its page faults in that frame's latency.
#pragma once

#include <algorithm>
#include <cstddef>
#include <deque>
#include <opencv2/core.hpp>

namespace mxr {

class MatPool {
 public:
  static constexpr int kWindow = 1024;  // acquisitions: 17 s of a 60 fps stream

  // A buffer of `size` and `type` that nobody else references. Its contents are stale.
  cv::Mat acquire(cv::Size size, int type) {
    if (acquired_ == kWindow) shrink();
    ++acquired_;
    cv::Mat* free = nullptr;
    std::size_t held = 1;  // the one handed out now
    for (cv::Mat& m : mats_) {
      if (!unused(m))
        ++held;
      else if (!free)
        free = &m;
    }
    most_held_ = std::max(most_held_, held);
    if (!free) free = &mats_.emplace_back();  // a deque keeps references to the others valid
    free->create(size, type);
    return *free;
  }

  std::size_t size() const { return mats_.size(); }

 private:
  // CV_XADD(.., 0) is an atomic read: other threads release their references.
  static bool unused(cv::Mat& m) { return m.u == nullptr || CV_XADD(&m.u->refcount, 0) == 1; }

  // Keeps one more buffer than were held at once at most over the window (the one handed
  // out each time included), dropping unused ones beyond that. Buffers are only ever taken
  // by acquire(), so no more than that are held now.
  void shrink() {
    for (auto it = mats_.begin(); it != mats_.end() && mats_.size() > most_held_ + 1;)
      it = unused(*it) ? mats_.erase(it) : std::next(it);
    acquired_ = 0;
    most_held_ = 0;
  }

  std::deque<cv::Mat> mats_;
  std::size_t most_held_ = 0;
  int acquired_ = 0;
};

}  // namespace mxr
