#include "runtime/tap.hpp"

#include <utility>

namespace mxr {

Tap::Tap(std::string port, QueueSpec spec, std::function<void()> wake)
    : port_(std::move(port)),
      spec_(spec),
      wake_(std::move(wake)),
      items_(static_cast<std::size_t>(spec.capacity) + 1) {}

Tap::Status Tap::next(Packet& out, std::chrono::nanoseconds timeout) {
  bool freed_room = false;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    auto until = deadline(timeout);
    if (!arrived_.wait_until(lock, until, [&] { return !items_.empty() || ended_ || closed_; })) return Status::Timeout;
    if (items_.empty()) return Status::Ended;
    freed_room = spec_.policy == QueuePolicy::Block && items_.size() >= static_cast<std::size_t>(spec_.capacity);
    out = items_.pop();
    size_.store(items_.size(), std::memory_order_release);
  }
  // The producer may have been held back by this full tap: it can fire again.
  if (freed_room && wake_) wake_();
  return Status::Ok;
}

Tap::Status Tap::next(Packet& out) {
  std::unique_lock<std::mutex> lock(mutex_);
  arrived_.wait(lock, [&] { return !items_.empty() || ended_ || closed_; });
  if (items_.empty()) return Status::Ended;
  bool freed_room = spec_.policy == QueuePolicy::Block && items_.size() >= static_cast<std::size_t>(spec_.capacity);
  out = items_.pop();
  size_.store(items_.size(), std::memory_order_release);
  lock.unlock();
  if (freed_room && wake_) wake_();
  return Status::Ok;
}

void Tap::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    lossy_.store(true, std::memory_order_release);
    while (!items_.empty()) pop_front_dropped();
  }
  arrived_.notify_all();  // a reader still waiting in next() returns Ended
  if (spec_.policy == QueuePolicy::Block && wake_) wake_();
}

bool Tap::ended() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ended_;
}

void Tap::pop_front_dropped() {
  items_.pop();
  size_.store(items_.size(), std::memory_order_release);
  dropped_.fetch_add(1, std::memory_order_relaxed);
}

void Tap::offer(const Packet& packet) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (ended_) return;
    offered_.fetch_add(1, std::memory_order_relaxed);
    if (closed_) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    // A `block` tap still read is never full here (its producer was held back), except
    // by the extra packets of a firing that emits several: like a `block` edge, it keeps them.
    bool lossless = spec_.policy == QueuePolicy::Block && !lossy_.load(std::memory_order_relaxed);
    while (!lossless && items_.size() >= static_cast<std::size_t>(spec_.capacity)) pop_front_dropped();
    items_.push(packet);
    size_.store(items_.size(), std::memory_order_release);
  }
  arrived_.notify_one();
}

void Tap::end_of_stream() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ended_ = true;
  }
  arrived_.notify_all();
}

void Tap::release() {
  std::lock_guard<std::mutex> lock(mutex_);
  lossy_.store(true, std::memory_order_release);
}

}  // namespace mxr
