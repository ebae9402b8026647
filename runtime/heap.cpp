#include "runtime/heap.hpp"

#include <cstddef>  // defines __GLIBC__ where the C library is glibc's
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mxr {

void tune_heap_for_long_runs() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  mallopt(M_TRIM_THRESHOLD, 8 << 20);
#endif
}

HeapTrimmer::HeapTrimmer(std::chrono::milliseconds period) {
#if defined(__GLIBC__)
  thread_ = std::thread([this, period] {
    std::unique_lock lock(m_);
    while (!wake_.wait_for(lock, period, [this] { return stop_; })) {
      lock.unlock();
      malloc_trim(0);
      lock.lock();
      ++trims_;
    }
  });
#else
  (void)period;
#endif
}

HeapTrimmer::~HeapTrimmer() {
  {
    std::lock_guard lock(m_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

int HeapTrimmer::trims() const {
  std::lock_guard lock(m_);
  return trims_;
}

}  // namespace mxr
