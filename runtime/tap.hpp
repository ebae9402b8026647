// A tap: a bounded queue from one output port of a running graph to a reader outside it
// (an application thread, the editor's previews, Python). It behaves as one more edge
// from that port, bounded by a QueueSpec:
//
// - `latest` (a mailbox of one) and `drop_oldest` never slow the graph: a packet the
//   reader has not taken in time is dropped and counted.
// - `block` is lossless: while it is full its producer is not scheduled, exactly as
//   behind a full `block` edge. A reader that is done calls close() (or drops the tap),
//   and a stop() releases every tap, so no tap can keep a run from ending.
//
// The stream ends when the producing node closes or the run ends; next() then returns
// what is still queued, and Ended after it.
//
//   auto tap = pipeline.tap("sphere.spheres", {.capacity = 1, .policy = mxr::QueuePolicy::Latest});
//   pipeline.start();
//   for (const mxr::Packet& p : *tap) use(p.get<mxr::Spheres3d>(), p.seq());
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "runtime/graph.hpp"
#include "runtime/packet.hpp"
#include "runtime/ring_queue.hpp"

namespace mxr {

// now + timeout, where a timeout too long to add (kForever) waits about a century.
inline std::chrono::steady_clock::time_point deadline(std::chrono::nanoseconds timeout) {
  constexpr std::chrono::nanoseconds kCentury = std::chrono::hours(24 * 365 * 100);
  return std::chrono::steady_clock::now() + std::min(timeout, kCentury);
}

class Tap {
 public:
  enum class Status { Ok, Timeout, Ended };

  // `wake` is called, from the reader's thread and without the tap's lock, when a
  // `block` tap stops holding back its producer (a packet taken from a full tap, close()).
  Tap(std::string port, QueueSpec spec, std::function<void()> wake = {});
  Tap(const Tap&) = delete;
  Tap& operator=(const Tap&) = delete;

  const std::string& port() const { return port_; }  // "node.port"
  const QueueSpec& spec() const { return spec_; }

  // The next packet, waiting at most `timeout`; Ended once the stream has ended and
  // everything queued has been taken. Any thread may read.
  Status next(Packet& out, std::chrono::nanoseconds timeout);
  Status next(Packet& out);  // waits as long as it takes
  // The reader is done: what is queued is dropped, from now on the tap drops every packet
  // instead of holding back its producer, and next() returns Ended.
  void close();

  // Packets the producer gave the tap, and those dropped (never taken by the reader).
  std::int64_t offered() const { return offered_.load(std::memory_order_relaxed); }
  std::int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  bool ended() const;

  // Iterates until the stream ends: for (const Packet& p : tap) ...
  class iterator {
   public:
    iterator() = default;
    explicit iterator(Tap* tap) : tap_(tap) { ++*this; }
    const Packet& operator*() const { return packet_; }
    const Packet* operator->() const { return &packet_; }
    iterator& operator++() {
      if (tap_->next(packet_) != Status::Ok) tap_ = nullptr;
      return *this;
    }
    bool operator==(const iterator& other) const { return tap_ == other.tap_; }

   private:
    Tap* tap_ = nullptr;
    Packet packet_;
  };
  iterator begin() { return iterator(this); }
  iterator end() { return iterator(); }

  // The producer's side, called by the scheduler.
  // True while this tap keeps its producer from firing: a full `block` tap still read.
  bool holds_back() const {
    return spec_.policy == QueuePolicy::Block &&
           size_.load(std::memory_order_acquire) >= static_cast<std::size_t>(spec_.capacity) &&
           !lossy_.load(std::memory_order_acquire);
  }
  void offer(const Packet& packet);
  void end_of_stream();  // the stream has ended
  void release();        // stop holding back (the run is stopping): drop instead

 private:
  void pop_front_dropped();  // under mutex_

  const std::string port_;
  const QueueSpec spec_;
  const std::function<void()> wake_;

  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  RingQueue<Packet> items_;  // under mutex_
  bool ended_ = false;       // under mutex_
  bool closed_ = false;      // under mutex_: the reader is done
  // Written under mutex_, read without it by holds_back().
  std::atomic<std::size_t> size_{0};
  std::atomic<bool> lossy_{false};  // closed or released: a `block` tap drops when full
  std::atomic<std::int64_t> offered_{0}, dropped_{0};
};

}  // namespace mxr
