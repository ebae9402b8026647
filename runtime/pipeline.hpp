// Embedding mxr: load a graph file, tap any output, push packets into source.push nodes,
// run it on the calling thread or its own, stop it, read its stats while it runs.
// graphrun, `graphrun serve` and the Python module are built on this.
//
//   mxr::Pipeline p = mxr::Pipeline::load("graphs/hand_ar.json", mxr::builtin_registry(),
//                                         {"cam.count=300"});
//   auto spheres = p.tap("sphere.spheres", {.capacity = 4, .policy = mxr::QueuePolicy::Latest});
//   p.start();                                   // or p.run() on this thread
//   for (const mxr::Packet& packet : *spheres)   // until the stream ends
//     for (const mxr::Sphere3d& s : packet.get<mxr::Spheres3d>()) ...;
//   p.wait();                                    // throws mxr::Error if the run failed
//
// Threads: tap(), open(), run() and start() belong to the thread that owns the pipeline
// and come before the run; stop(), push(), end_stream(), stats(), state(), wait() and
// reading taps are safe from any thread. The main-thread partition (GLFW/OpenGL) runs on
// the thread that runs the graph: run()'s caller, or the thread start() makes.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"
#include "runtime/tap.hpp"

namespace mxr {

class Pipeline {
 public:
  enum class State {
    Loaded,     // not run yet
    Running,
    Succeeded,  // every stream ended (or was stopped) and every node closed
    Failed,     // a node failed to open or threw: error() says which and why
  };
  static constexpr std::chrono::nanoseconds kForever = std::chrono::nanoseconds::max();

  // Loads and checks a graph file; --set style overrides "id.param=value". Throws
  // mxr::GraphError with every problem, each with file:line:col and JSON pointer.
  static Pipeline load(const std::string& path, const Registry& registry,
                       const std::vector<std::string>& overrides = {}, RunOptions options = {});
  static Pipeline from_text(std::string_view text, const std::string& file, const Registry& registry,
                            const std::vector<std::string>& overrides = {}, RunOptions options = {});
  explicit Pipeline(Graph graph, RunOptions options = {});
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;
  // A run still going is stopped and waited for.
  ~Pipeline();

  const Graph& graph() const;
  Scheduler& scheduler();  // progress, trace

  // A tap on output "node.port", before the run (mxr::Error for an unknown port).
  std::shared_ptr<Tap> tap(const std::string& output, QueueSpec queue = {});

  // Builds and opens every node (run() and start() do it when it was not done).
  // Throws mxr::Error naming the node that failed.
  void open();
  // Runs on the calling thread until the run ends; throws mxr::Error if it failed.
  void run();
  // Opens (throwing as open() does, once opening is over) and runs on a thread of its
  // own: the same thread, so a main-thread partition works. After an explicit open() a
  // graph with a main-thread partition is refused (mxr::Error saying what to do instead):
  // its nodes were opened on the caller's thread and would run on another.
  void start();
  // Sources end their streams now, taps stop holding back, the graph drains.
  void stop();
  // Until a started run has ended; throws mxr::Error if it failed.
  void wait();
  // As wait(), at most `timeout`: false if still running. Does not throw.
  bool wait_for(std::chrono::nanoseconds timeout);

  State state() const;
  std::string error() const;  // "" unless Failed
  // A snapshot, also while running (`graphrun --stats-json` is stats().to_json()).
  RunStats stats() const;

  // Feeds source.push node `node` (after open()): see Scheduler::push. A packet with
  // seq < 0 takes the next seq, capture 0 the time of the push.
  PushResult push(const std::string& node, Packet packet, std::chrono::nanoseconds timeout = kForever);
  template <class T>
  PushResult push(const std::string& node, T value, std::chrono::nanoseconds timeout = kForever) {
    return push(node, Packet::make<T>(std::move(value), -1, 0), timeout);
  }
  // Ends that node's stream once what was pushed has been emitted.
  void end_stream(const std::string& node);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mxr
