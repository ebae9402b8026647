// The scheduler: runs a loaded graph with a thread pool per partition and the calling
// thread for the main-thread partition, over one bounded queue per edge.
//
// - A node fires when every connected Seq input holds a packet of the same seq (older
//   ones are dropped and counted), or, with only Latest inputs, when one of them has news.
// - A full `block` queue makes its producer not ready; no thread ever blocks on a queue.
//   `drop_oldest` and `latest` queues never hold back their producer.
// - One firing of a node at a time; different nodes work on different frames at once.
// - End of stream flows from the sources: a node whose Seq input has ended runs close()
//   and ends its outputs; the run ends when every node has closed.
// - A node that throws stops the run (RunError names node, type and seq), unless its
//   on_error is "skip": then that firing's outputs are dropped and counted.
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "runtime/graph.hpp"
#include "runtime/stats.hpp"

namespace mxr {

struct RunOptions {
  std::int64_t max_frames = -1;  // caps every source (graphrun --frames)
  bool trace = false;            // keep one TraceEvent per firing
};

class Scheduler {
 public:
  Scheduler(const Graph& graph, RunOptions options = {});
  ~Scheduler();
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  // Builds and opens every node on the calling thread, in file order. Throws mxr::Error
  // naming the node when one fails to open.
  void open();
  // Runs to the end of every stream. Call from the main thread: the main-thread partition
  // runs here. Throws mxr::Error when a node failed.
  void run();
  // Thread-safe: sources end their streams now; the rest of the graph drains.
  void request_stop();

  RunStats stats() const;
  json trace_json() const;
  // Packets emitted by the source that is furthest along, and the stream length when
  // every source knows it (-1 otherwise); for a progress bar.
  std::int64_t progress_done() const { return progress_done_.load(std::memory_order_relaxed); }
  std::int64_t progress_total() const { return progress_total_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<std::int64_t> progress_done_{0};
  std::int64_t progress_total_ = -1;
};

}  // namespace mxr
