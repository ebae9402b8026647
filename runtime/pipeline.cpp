#include "runtime/pipeline.hpp"

#include <atomic>
#include <condition_variable>
#include <future>
#include <mutex>
#include <thread>

namespace mxr {

struct Pipeline::Impl {
  Graph graph;
  Scheduler scheduler;  // refers to `graph`: Impl never moves
  std::atomic<bool> opened{false};  // read by pushing threads
  bool ran = false;

  mutable std::mutex mutex;
  std::condition_variable ended;
  State state = State::Loaded;  // under mutex
  std::string error;            // under mutex

  std::mutex join_mutex;
  std::thread thread;  // start()'s; joined under join_mutex

  Impl(Graph g, RunOptions options) : graph(std::move(g)), scheduler(graph, options) {}
  ~Impl() {
    if (thread.joinable()) {
      scheduler.request_stop();
      thread.join();
    }
  }

  void set_state(State s, std::string message = "") {
    {
      std::lock_guard<std::mutex> lock(mutex);
      state = s;
      error = std::move(message);
    }
    ended.notify_all();
  }

  void begin_run() {
    if (ran) throw Error("a pipeline runs once; load the graph again to run it again");
    ran = true;
    if (!opened) open();
    set_state(State::Running);
  }

  void open() {
    if (opened) return;
    try {
      scheduler.open();
    } catch (const std::exception& e) {
      set_state(State::Failed, e.what());
      throw;
    }
    opened = true;
  }

  // Runs on the calling thread; records how it ended.
  void run_here() {
    try {
      scheduler.run();
    } catch (const std::exception& e) {
      set_state(State::Failed, e.what());
      throw;
    }
    set_state(State::Succeeded);
  }

  void join() {
    std::lock_guard<std::mutex> lock(join_mutex);
    if (thread.joinable() && thread.get_id() != std::this_thread::get_id()) thread.join();
  }

  int node(const std::string& id) const {
    int n = graph.find_node(id);
    if (n < 0) throw Error("no node '" + id + "' in " + (graph.name.empty() ? graph.file : graph.name));
    return n;
  }
};

Pipeline Pipeline::load(const std::string& path, const Registry& registry,
                        const std::vector<std::string>& overrides, RunOptions options) {
  return Pipeline(load_graph_file(path, registry, overrides), options);
}

Pipeline Pipeline::from_text(std::string_view text, const std::string& file, const Registry& registry,
                             const std::vector<std::string>& overrides, RunOptions options) {
  return Pipeline(load_graph_text(text, file, registry, overrides), options);
}

Pipeline::Pipeline(Graph graph, RunOptions options)
    : impl_(std::make_unique<Impl>(std::move(graph), options)) {}
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;
Pipeline::~Pipeline() = default;

const Graph& Pipeline::graph() const { return impl_->graph; }
Scheduler& Pipeline::scheduler() { return impl_->scheduler; }

std::shared_ptr<Tap> Pipeline::tap(const std::string& output, QueueSpec queue) {
  if (impl_->ran) throw Error("tap '" + output + "': taps are attached before the run");
  auto dot = output.find('.');
  if (dot == std::string::npos) throw Error("tap: expected \"node.port\", got \"" + output + "\"");
  int n = impl_->node(output.substr(0, dot));
  const NodeInstance& inst = impl_->graph.nodes[n];
  const std::string port = output.substr(dot + 1);
  const auto& outs = inst.type->spec.outputs;
  for (std::size_t i = 0; i < outs.size(); ++i)
    if (outs[i].name == port) return impl_->scheduler.tap({n, static_cast<int>(i)}, queue);
  std::string names;
  for (const auto& o : outs) names += (names.empty() ? "" : ", ") + o.name;
  throw Error("tap: node '" + inst.id + "' (" + inst.type->spec.type + ") has no output '" + port + "' (" +
              (names.empty() ? "it has none" : "it has " + names) + ")");
}

void Pipeline::open() { impl_->open(); }

void Pipeline::run() {
  impl_->begin_run();
  impl_->run_here();
}

// Opens on the thread it makes, unless open() was called: a main-thread partition's nodes
// open and run on one thread (render.scene's OpenGL context is current where it was made).
void Pipeline::start() {
  if (impl_->ran) throw Error("a pipeline runs once; load the graph again to run it again");
  if (impl_->opened)
    for (const PartitionSpec& part : impl_->graph.partitions)
      if (part.main_thread)
        throw Error("start(): partition '" + part.name +
                    "' is main_thread, so its nodes open and run on one thread, but open() has already "
                    "opened them on this one: call start() without open() (it opens on the thread it "
                    "runs on), or run() on the thread that called open()");
  std::promise<void> opened;
  std::future<void> open_result = opened.get_future();
  impl_->thread = std::thread([impl = impl_.get(), opened = std::move(opened)]() mutable {
    try {
      impl->begin_run();
    } catch (const std::exception&) {
      opened.set_exception(std::current_exception());
      return;
    }
    opened.set_value();
    try {
      impl->run_here();
    } catch (const std::exception&) {
      // Recorded by run_here(); wait() rethrows it.
    }
  });
  try {
    open_result.get();
  } catch (const std::exception&) {
    impl_->join();
    throw;
  }
}

void Pipeline::stop() { impl_->scheduler.request_stop(); }

void Pipeline::wait() {
  {
    std::unique_lock<std::mutex> lock(impl_->mutex);
    if (impl_->state == State::Loaded) throw Error("wait: the pipeline was not started");
    impl_->ended.wait(lock, [&] { return impl_->state != State::Running; });
    if (impl_->state == State::Failed) {
      std::string message = impl_->error;
      lock.unlock();
      impl_->join();
      throw Error(message);
    }
  }
  impl_->join();
}

bool Pipeline::wait_for(std::chrono::nanoseconds timeout) {
  {
    std::unique_lock<std::mutex> lock(impl_->mutex);
    auto until = deadline(timeout);
    if (!impl_->ended.wait_until(lock, until, [&] {
          return impl_->state == State::Succeeded || impl_->state == State::Failed;
        }))
      return false;
  }
  impl_->join();
  return true;
}

Pipeline::State Pipeline::state() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->state;
}

std::string Pipeline::error() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->error;
}

RunStats Pipeline::stats() const { return impl_->scheduler.stats(); }

PushResult Pipeline::push(const std::string& node, Packet packet, std::chrono::nanoseconds timeout) {
  if (!impl_->opened) throw Error("push into '" + node + "' before the pipeline is open");
  return impl_->scheduler.push(impl_->node(node), std::move(packet), timeout);
}

void Pipeline::end_stream(const std::string& node) { impl_->scheduler.end_stream(impl_->node(node)); }

}  // namespace mxr
