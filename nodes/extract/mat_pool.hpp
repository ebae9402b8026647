// Output buffers for nodes that emit a cv::Mat per firing. An emitted value is shared
// downstream and immutable, so a buffer is handed out again only once no packet holds it
// (its refcount is back to the pool's own reference). In steady state nothing allocates.
#pragma once

#include <deque>
#include <opencv2/core.hpp>

namespace mxr {

class MatPool {
 public:
  // A buffer of `size` and `type` that nobody else references. Its contents are stale.
  cv::Mat acquire(cv::Size size, int type) {
    for (cv::Mat& m : mats_) {
      // CV_XADD(.., 0) is an atomic read: other threads release their references.
      if (m.u != nullptr && CV_XADD(&m.u->refcount, 0) == 1) {
        m.create(size, type);
        return m;
      }
    }
    mats_.emplace_back(size, type);
    return mats_.back();
  }

 private:
  std::deque<cv::Mat> mats_;
};

}  // namespace mxr
