// A fixed set of worker threads that run the bands (of rows, of tags) of one frame; the
// caller runs band 0. Nodes own one, so that no frame starts threads.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mxr {

class BandPool {
 public:
  explicit BandPool(int threads);
  ~BandPool();
  BandPool(const BandPool&) = delete;
  BandPool& operator=(const BandPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Runs band(0) .. band(size() - 1) at once and returns when all are done.
  void run(const std::function<void(int)>& band);

 private:
  void work(int index);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* job_ = nullptr;
  int pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
};

}  // namespace mxr
