#include "nodes/opencv_parallel.hpp"

#include <memory>
#include <opencv2/core/parallel/backend/parallel_for.tbb.hpp>
#include <opencv2/core/parallel/parallel_backend.hpp>

#include "runtime/scheduler.hpp"

#if MXR_TSAN_ANNOTATE
#include <sanitizer/tsan_interface.h>
#endif

namespace mxr {

namespace {

// Under TSan this file is not instrumented (CMakeLists.txt: TBB synchronises inside libtbb,
// which TSan does not see), so it tells TSan what the loop orders: the caller's writes
// before a stripe, and every stripe before the caller goes on.
#if MXR_TSAN_ANNOTATE
inline void happens_before(void* token) { __tsan_release(token); }
inline void happens_after(void* token) { __tsan_acquire(token); }
#else
inline void happens_before(void*) {}
inline void happens_after(void*) {}
#endif

class PartitionParallelFor final : public cv::parallel::ParallelForAPI {
 public:
  void parallel_for(int tasks, FN_parallel_for_body_cb_t body, void* data) override {
    if (this_thread_partition_threads() == 1) {
      body(0, tasks, data);
      return;
    }
    Loop loop{body, data};
    happens_before(&loop);
    tbb_.parallel_for(tasks, &Loop::stripes, &loop);
    happens_after(&loop);
  }
  int getThreadNum() const override { return this_thread_partition_threads() == 1 ? 0 : tbb_.getThreadNum(); }
  int getNumThreads() const override { return this_thread_partition_threads() == 1 ? 1 : tbb_.getNumThreads(); }
  int setNumThreads(int threads) override { return tbb_.setNumThreads(threads); }
  const char* getName() const override { return "mxr partitions, else tbb"; }

 private:
  struct Loop {
    FN_parallel_for_body_cb_t body;
    void* data;
    static void stripes(int begin, int end, void* self) {
      auto* loop = static_cast<Loop*>(self);
      happens_after(loop);
      loop->body(begin, end, loop->data);
      happens_before(loop);
    }
  };

  cv::parallel::tbb::ParallelForBackend tbb_;
};

}  // namespace

void use_partition_parallel_for() {
  cv::parallel::setParallelForBackend(std::make_shared<PartitionParallelFor>());
}

}  // namespace mxr
