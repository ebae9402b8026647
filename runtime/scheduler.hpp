// The scheduler: runs a loaded graph with a thread pool per partition and the calling
// thread for the main-thread partition, over one bounded queue per edge.
//
// - A node fires when every connected Seq input holds a packet of the same seq (older
//   ones are dropped and counted), or, with only Latest inputs, when one of them has news.
// - A full `block` queue makes its producer not ready; no thread ever blocks on a queue.
//   `drop_oldest` and `latest` queues never hold back their producer.
// - One firing of a node at a time; different nodes work on different frames at once.
// - End of stream flows from the sources: a node whose Seq input has ended runs close()
//   and ends its outputs; the run ends when every node has closed. A node whose every
//   consumer has closed closes too (a longer source into a join that has ended stops);
//   what it still sends them is dropped and counted.
// - A node that throws stops the run (RunError names node, type and seq), unless its
//   on_error is "skip": then that firing's outputs are dropped and counted.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <vector>

#include "runtime/graph.hpp"
#include "runtime/stats.hpp"
#include "runtime/tap.hpp"

namespace mxr {

struct RunOptions {
  std::int64_t max_frames = -1;  // caps every source (graphrun --frames)
  std::string trace;             // stream one trace event per firing to this file ("" = none)
};

enum class PushResult {
  Pushed,   // the packet is in the source's inbox
  Timeout,  // a full `block` inbox did not make room in time; the packet was not taken
  Ended,    // the source's stream has ended (end_stream, stop, the run is over)
};

class Scheduler {
 public:
  Scheduler(const Graph& graph, RunOptions options = {});
  ~Scheduler();
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  // Builds and opens every node on the calling thread, in file order. Throws mxr::Error
  // naming the node when one fails to open, or when the trace file cannot be written.
  void open();
  // Runs to the end of every stream. Call from the main thread: the main-thread partition
  // runs here. Throws mxr::Error when a node failed.
  void run();
  // Thread-safe: sources end their streams now; the rest of the graph drains. Taps stop
  // holding back their producers.
  void request_stop();

  // Before run(): a tap on an output port (see runtime/tap.hpp).
  std::shared_ptr<Tap> tap(Endpoint output, QueueSpec spec);
  // Thread-safe, after open(): feeds a source that has an inbox (source.push). A packet
  // with seq < 0 gets the one after the last pushed, capture 0 the time of the push; seqs
  // must increase (mxr::Error otherwise, as for a packet the source's check refuses).
  // A full `block` inbox waits up to `timeout` for room.
  PushResult push(int node, Packet packet, std::chrono::nanoseconds timeout);
  // Thread-safe: that source's stream ends once its inbox is empty.
  void end_stream(int node);

  RunStats stats() const;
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

// The thread count of the partition whose thread calls this, inside Scheduler::run() (1 for
// the main-thread partition); 0 on any other thread. Libraries' own thread pools can follow
// it (nodes/opencv_parallel.hpp does for OpenCV's).
int this_thread_partition_threads();

}  // namespace mxr
