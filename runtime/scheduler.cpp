#include "runtime/scheduler.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <limits>
#include <mutex>
#include <thread>

#include "runtime/feed.hpp"
#include "runtime/log.hpp"
#include "runtime/ring_queue.hpp"

namespace mxr {

namespace {

Nanos now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

constexpr Nanos kNever = std::numeric_limits<Nanos>::max();

// Firings are often shorter than a futex sleep and wake-up, so a thread that finds the
// lock taken, or no work, spins a little before it blocks. The bound is a time, as a
// pause takes 10 to 140 cycles by CPU (2000 of them take 59 us on a Zen VM), and a thread
// that spins for a camera frame 33 ms away only burns CPU.
constexpr Nanos kSpinNs = 5'000;

// A firing this short costs less than handing it to another core: the lock and the
// scheduler's cache lines move over, and its inputs are cold there. A thread leaves such a
// node to the thread of its partition that is in a firing as short, which takes it within
// microseconds.
constexpr Nanos kCheapFiring = 20'000;

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Spins while `waiting()` holds, until `deadline` (now_ns()); false if it still held then.
// A deadline of 0 is set kSpinNs after the first clock read, which comes after 16 tries
// (most waits end sooner); a caller that spins again keeps the deadline it got.
template <class F>
bool spin_while(F waiting, Nanos& deadline) {
  for (;;) {
    for (int i = 0; i < 16; ++i) {
      if (!waiting()) return true;
      cpu_relax();
    }
    const Nanos now = now_ns();
    if (deadline == 0) deadline = now + kSpinNs;
    else if (now >= deadline) return false;
  }
}

void lock_spinning(std::unique_lock<std::mutex>& lock) {
  Nanos deadline = 0;
  if (!spin_while([&] { return !lock.try_lock(); }, deadline)) lock.lock();
}

}  // namespace

// The scheduler's state and the promises it keeps.
//
// Locking: everything here is guarded by Impl::mutex (one lock), except
//   - what a node's firing touches (its Node object, inputs, outputs, seq, capture,
//     pushed, end_requested): only the thread running it, between taking it from the ready
//     list and publishing, which both happen under the lock;
//   - Partition::ready_count, read without the lock by threads spinning for work;
//   - the trace writer, which has its own lock, so no file is written under this one.
//
// A node is in exactly one of these states, changed only under the lock:
//   waiting   (!queued, !running, !finished): evaluate() decides whether it can fire;
//   queued    on its partition's ready list, at most once (make_ready); the thread that
//             takes a join checks its matched set again, since a lossy queue may have
//             replaced one of its packets meanwhile;
//   running   taken by one thread of its partition; one firing at a time;
//   finished  close() has run, once; it never fires again.
// evaluate(n) runs whenever what n depends on may have changed: a packet arrived on one of
// its inputs, one of its out queues freed room or closed, a tap freed room, the stop, a
// push, its timer. Whoever makes a node ready wakes a thread of its partition, unless the
// caller is that partition's thread publishing and takes the node itself next, or the node
// is cheap (its mean firing under kCheapFiring) and a thread of the partition is in a cheap
// firing (Partition::cheap_running): that thread takes it next. A thread takes the oldest
// ready node, or, while another thread is in a cheap firing, the oldest that is not cheap;
// a thread that starts a firing that is not cheap wakes another for what is left.
//
// Queues (one per edge):
//   - pushed = delivered + dropped + queued, always; delivered counts what the consumer
//     took, dropped what a policy, a stale join input, a stall relief or a closed consumer
//     threw away. A node's dropped is the sum over its input edges (and its inbox).
//   - A `block` queue holds back its producer (not ready) while it holds capacity packets;
//     no thread ever waits on a queue.
//   - ended: the producer has closed; closed: the consumer has closed, what was queued is
//     dropped and so is whatever is pushed later, and the producer is never held back.
//   - A node whose every out edge is closed (and that has no tap) is closed too: a source
//     ends its stream, so a longer source stops when the join it feeds has ended.
// Seqs increase along every edge. A paced source's partition sleeps no longer than its
// next fire time while the source can fire, and is woken when room frees for it. A thread
// asleep until a time is woken early only when a source is due before every sleeper's
// time (Partition::armed), so threads that share a paced partition sleep between frames
// instead of waking each other.
struct Scheduler::Impl {
  struct Queue {
    int edge = 0;
    int producer = 0, consumer = 0, port = 0;
    QueueSpec spec;
    RingQueue<Packet> items;
    bool ended = false;   // the producer has closed
    bool closed = false;  // the consumer has closed
    EdgeStats stats;
  };

  // A source fed from outside (FeedOpenContext::set_inbox): packets pushed, not yet emitted.
  struct Inbox {
    QueueSpec spec;
    std::function<std::string(const Packet&)> check;  // immutable after open
    RingQueue<Packet> items;
    bool ended = false;  // end_stream, stop or the end of the run: pushes are refused
    std::int64_t last_seq = -1;
    std::condition_variable room;  // pushers waiting on a full `block` inbox
  };

  // Lets a tap wake its producer's scheduler from a reader's thread, and never one that
  // is gone: the scheduler clears `impl` (under `mutex`) when it is destroyed.
  struct Waker {
    std::mutex mutex;
    Impl* impl = nullptr;
  };

  struct NodeState {
    const NodeInstance* inst = nullptr;
    std::unique_ptr<Node> node;
    std::shared_ptr<spdlog::logger> log;  // named by the node's id
    int partition = 0;
    std::vector<int> in_queue;                // per input port: queue index, or -1
    std::vector<std::vector<int>> out_queues; // per output port
    std::vector<std::vector<std::shared_ptr<Tap>>> out_taps;  // per output port
    std::unique_ptr<Inbox> inbox;             // a source fed from outside
    std::vector<Packet> sticky;               // per input: newest packet of a Latest input
    bool has_seq_inputs = false;
    bool source = false, sink = false;
    int out_edges = 0, open_out_edges = 0;  // out queues, and those whose consumer is open
    bool has_taps = false;

    bool running = false, queued = false, closing = false, finished = false;
    Nanos cost = -1;            // mean firing time, a running average; -1 before the first
    bool firing_cheap = false;  // the firing in hand counts in its partition's cheap_running
    // Sources.
    double fps = 0;
    std::int64_t length = -1, end_after = -1;
    Nanos next_fire = 0;
    std::int64_t next_seq = 0;
    bool source_ended = false;

    // The firing in hand (touched only by the thread running it).
    std::vector<Packet> inputs;
    std::vector<std::vector<Packet>> outputs;
    std::int64_t seq = 0;
    Nanos capture = 0;
    Packet pushed;  // a fed source's packet for this firing
    bool end_requested = false;

    NodeStats stats;
  };

  struct Partition {
    PartitionSpec spec;
    std::deque<int> ready;
    std::atomic<int> ready_count{0};  // ready.size(), for threads spinning without the lock
    std::condition_variable wake;
    int idle = 0;         // threads waiting on `wake`
    int cheap_running = 0;  // threads in a cheap firing: each takes the next ready node
    // By thread of the partition: the time it sleeps until (kNever: awake, or asleep until
    // woken).
    std::vector<Nanos> armed;
    Nanos first_armed() const { return *std::min_element(armed.begin(), armed.end()); }
    std::vector<int> sources;
  };

  // Latency per frame, capture to the last sink that finished it: a frame's worst latency
  // so far waits in its slot until a newer frame needs the slot.
  struct LatencySlot {
    std::int64_t seq = -1;
    Nanos worst = 0;
  };
  static constexpr std::size_t kLatencySlots = 64;

  class FiringContext;
  class NodeOpenContext;

  const Graph& graph;
  RunOptions options;
  Scheduler& owner;
  std::vector<NodeState> nodes;
  std::vector<Queue> queues;
  std::vector<std::unique_ptr<Partition>> partitions;

  mutable std::mutex mutex;
  std::condition_variable done_cv;
  int running_count = 0;
  int finished_count = 0;
  bool stop_requested = false;
  bool done = false;
  std::string failure;
  Nanos started = 0, ended = 0;
  double cpu_started = 0, cpu_ended = 0;  // process_cpu_s() at started and ended
  std::int64_t wakeups = 0;               // returns from a worker's wait on its partition
  Histogram latency;
  std::array<LatencySlot, kLatencySlots> pending_latency{};
  std::int64_t frames = 0;
  std::unique_ptr<TraceWriter> trace;  // its own lock; written from the firing thread
  std::shared_ptr<Waker> waker = std::make_shared<Waker>();
  WarnOnce stale_drops{"a join dropped packets that can never be matched on a lossless (block) edge"};
  WarnOnce stalls{"the scheduler relieved a stall: every node waited, a full input queue gave up its oldest packets"};

  Impl(const Graph& g, RunOptions o, Scheduler& s) : graph(g), options(o), owner(s) { waker->impl = this; }
  ~Impl() {
    std::lock_guard<std::mutex> lock(waker->mutex);
    waker->impl = nullptr;
  }

  static thread_local int current_partition;
  static thread_local int current_thread;
  static thread_local bool publishing;  // this thread is in publish(); it takes the next ready node itself

  void build();
  void open_all();
  void run();
  // thread_index numbers the run's threads (the main one 0); slot, the partition's.
  void worker(int partition, int thread_index, int slot);

  // Readiness; all under the mutex.
  void evaluate(int n);
  bool outputs_have_room(const NodeState& s) const;
  bool align_inputs(NodeState& s);  // true when a Seq-synchronized set is at the fronts
  bool inputs_ended(const NodeState& s) const;
  void make_ready(int n);
  bool cheap(const NodeState& s) const { return s.cost >= 0 && s.cost < kCheapFiring && !s.closing; }
  int pick_ready(const Partition& p) const;
  Nanos next_timer(const Partition& p);
  void take_inputs(NodeState& s);
  void fire(int n);
  void publish(int n, Nanos duration, bool ok);
  void push(Queue& q, const Packet& p);
  void drop(Queue& q);
  void record_latency(std::int64_t seq, Nanos latency);
  void flush_latency();
  void finish(int n);
  void resolve_stall();
  void fail(std::string message);
  void end_inbox(NodeState& s);
  void end_taps();
  bool waits_on_outside() const;
};

namespace {
thread_local int partition_threads = 0;  // this_thread_partition_threads()
}  // namespace

int this_thread_partition_threads() { return partition_threads; }

thread_local int Scheduler::Impl::current_partition = -1;
thread_local int Scheduler::Impl::current_thread = 0;
thread_local bool Scheduler::Impl::publishing = false;

class Scheduler::Impl::FiringContext final : public Context, public FeedContext {
 public:
  explicit FiringContext(NodeState& s) : s_(s) {}
  std::int64_t seq() const override { return s_.seq; }
  Nanos capture() const override { return s_.capture; }
  spdlog::logger& log() const override { return *s_.log; }
  const Packet* packet(int index) const override {
    if (index < 0 || index >= static_cast<int>(s_.inputs.size())) return nullptr;
    const Packet& p = s_.inputs[index];
    return p.empty() ? nullptr : &p;
  }
  void emit_packet(int index, Packet packet) override {
    const auto& outs = s_.inst->type->spec.outputs;
    if (index < 0 || index >= static_cast<int>(outs.size()))
      throw Error("emit on output #" + std::to_string(index) + ", which does not exist");
    if (packet.empty()) throw Error("output '" + outs[index].name + "' was given an empty packet");
    if (outs[index].cpp_type != typeid(Packet) && packet.type() != outs[index].cpp_type)
      throw Error("output '" + outs[index].name + "' (" + outs[index].type + ") was given a " +
                  packet.type().name());
    s_.outputs[index].push_back(std::move(packet));
  }
  bool output_connected(int index) const override {
    // Taps are attached before the run, edges before open: both are fixed now.
    return index >= 0 && index < static_cast<int>(s_.out_queues.size()) &&
           !(s_.out_queues[index].empty() && s_.out_taps[index].empty());
  }
  void end_of_stream() override { s_.end_requested = true; }
  const Packet* pushed() const override { return s_.pushed.empty() ? nullptr : &s_.pushed; }

 private:
  NodeState& s_;
};

class Scheduler::Impl::NodeOpenContext final : public OpenContext, public FeedOpenContext {
 public:
  NodeOpenContext(NodeState& s, const Graph& g) : s_(s), graph_(g) {}
  const std::string& node_id() const override { return s_.inst->id; }
  spdlog::logger& log() const override { return *s_.log; }
  void set_fps(double fps) override { s_.fps = fps; }
  void set_length(std::int64_t frames) override { s_.length = frames; }
  void end_after(std::int64_t packets) override { s_.end_after = packets; }
  std::string input_type(int index) const override {
    if (index < 0 || index >= static_cast<int>(s_.in_queue.size()) || s_.in_queue[index] < 0) return "";
    return graph_.edges[s_.in_queue[index]].type;
  }
  const PortType* port_type(const std::string& name) const override {
    return graph_.port_types ? graph_.port_types->find(name) : nullptr;
  }
  void set_inbox(QueueSpec spec, std::function<std::string(const Packet&)> check) override {
    if (!s_.source) throw Error("only a source can be fed from outside");
    if (spec.policy == QueuePolicy::Latest) spec.capacity = 1;
    s_.inbox = std::make_unique<Inbox>();
    s_.inbox->spec = spec;
    s_.inbox->check = std::move(check);
    s_.inbox->items = RingQueue<Packet>(static_cast<std::size_t>(spec.capacity) + 1);
  }

 private:
  NodeState& s_;
  const Graph& graph_;
};

void Scheduler::Impl::build() {
  for (const PartitionSpec& ps : graph.partitions) {
    auto p = std::make_unique<Partition>();
    p->spec = ps;
    if (!p->spec.main_thread && p->spec.threads <= 0)
      p->spec.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    p->armed.assign(p->spec.main_thread ? 1 : p->spec.threads, kNever);
    partitions.push_back(std::move(p));
  }
  nodes.resize(graph.nodes.size());
  for (std::size_t i = 0; i < graph.nodes.size(); ++i) {
    NodeState& s = nodes[i];
    s.inst = &graph.nodes[i];
    s.log = make_logger(s.inst->id);
    const NodeSpec& spec = s.inst->type->spec;
    s.partition = s.inst->partition;
    s.in_queue.assign(spec.inputs.size(), -1);
    s.out_queues.resize(spec.outputs.size());
    s.out_taps.resize(spec.outputs.size());
    s.sticky.resize(spec.inputs.size());
    s.inputs.resize(spec.inputs.size());
    s.outputs.resize(spec.outputs.size());
    for (auto& o : s.outputs) o.reserve(4);
    s.source = spec.is_source();
    s.sink = spec.is_sink();
    s.stats.id = s.inst->id;
    s.stats.type = spec.type;
    if (s.source) partitions[s.partition]->sources.push_back(static_cast<int>(i));
  }
  queues.resize(graph.edges.size());
  for (std::size_t e = 0; e < graph.edges.size(); ++e) {
    const EdgeSpec& edge = graph.edges[e];
    Queue& q = queues[e];
    q.edge = static_cast<int>(e);
    q.producer = edge.from.node;
    q.consumer = edge.to.node;
    q.port = edge.to.port;
    q.spec = edge.queue;
    q.items = RingQueue<Packet>(static_cast<std::size_t>(edge.queue.capacity) + 1);
    q.stats.from = graph.port_name(edge.from, true);
    q.stats.to = graph.port_name(edge.to, false);
    q.stats.capacity = edge.queue.capacity;
    nodes[edge.to.node].in_queue[edge.to.port] = static_cast<int>(e);
    nodes[edge.from.node].out_queues[edge.from.port].push_back(static_cast<int>(e));
    ++nodes[edge.from.node].out_edges;
    ++nodes[edge.from.node].open_out_edges;
    if (graph.nodes[edge.to.node].type->spec.inputs[edge.to.port].sync == Sync::Seq)
      nodes[edge.to.node].has_seq_inputs = true;
  }
}

void Scheduler::Impl::open_all() {
  const Nanos start = now_ns();
  if (!options.trace.empty()) {
    std::vector<std::pair<std::string, std::string>> names;
    for (const NodeState& s : nodes) names.emplace_back(s.inst->id, s.inst->type->spec.type);
    trace = std::make_unique<TraceWriter>(options.trace, std::move(names));
  }
  for (NodeState& s : nodes) {
    s.node = s.inst->type->make();
    NodeOpenContext ctx(s, graph);
    try {
      s.node->open(s.inst->params, ctx);
    } catch (const std::exception& e) {
      throw Error("node '" + s.inst->id + "' (" + s.inst->type->spec.type + "): " + e.what());
    }
  }
  runtime_log().debug("opened {} nodes in {:.1f} ms", nodes.size(), static_cast<double>(now_ns() - start) / 1e6);
  // The stream is as long as its longest source, when every source knows its length.
  std::int64_t total = 0;
  for (const NodeState& s : nodes) {
    std::int64_t length = s.length >= 0 ? s.length : s.end_after;
    if (s.source) total = (length < 0 || total < 0) ? -1 : std::max(total, length);
  }
  if (options.max_frames >= 0) total = total < 0 ? options.max_frames : std::min(total, options.max_frames);
  owner.progress_total_ = total;
}

bool Scheduler::Impl::outputs_have_room(const NodeState& s) const {
  for (const auto& port : s.out_queues)
    for (int qi : port) {
      const Queue& q = queues[qi];
      if (q.spec.policy == QueuePolicy::Block && q.items.size() >= static_cast<std::size_t>(q.spec.capacity))
        return false;
    }
  for (const auto& port : s.out_taps)
    for (const auto& tap : port)
      if (tap->holds_back()) return false;
  return true;
}

bool Scheduler::Impl::align_inputs(NodeState& s) {
  const auto& ins = s.inst->type->spec.inputs;
  while (true) {
    std::int64_t newest = std::numeric_limits<std::int64_t>::min();
    bool all_present = true;
    for (std::size_t p = 0; p < ins.size(); ++p) {
      if (s.in_queue[p] < 0 || ins[p].sync != Sync::Seq) continue;
      const Queue& q = queues[s.in_queue[p]];
      if (q.items.empty()) all_present = false;
      else newest = std::max(newest, q.items.front().seq());
    }
    if (newest == std::numeric_limits<std::int64_t>::min()) return false;
    // Anything older than the newest front can never be matched: drop it.
    bool dropped = false;
    for (std::size_t p = 0; p < ins.size(); ++p) {
      if (s.in_queue[p] < 0 || ins[p].sync != Sync::Seq) continue;
      Queue& q = queues[s.in_queue[p]];
      while (!q.items.empty() && q.items.front().seq() < newest) {
        if (q.spec.policy == QueuePolicy::Block)
          stale_drops(runtime_log(), "{} -> {}, seq {}", q.stats.from, q.stats.to, q.items.front().seq());
        drop(q);
        dropped = true;
        evaluate(q.producer);  // room freed upstream
      }
    }
    if (!dropped) return all_present;
  }
}

bool Scheduler::Impl::inputs_ended(const NodeState& s) const {
  const auto& ins = s.inst->type->spec.inputs;
  bool any_connected = false, all_latest_done = true;
  for (std::size_t p = 0; p < ins.size(); ++p) {
    if (s.in_queue[p] < 0) continue;
    any_connected = true;
    const Queue& q = queues[s.in_queue[p]];
    bool done_here = q.ended && q.items.empty();
    if (ins[p].sync == Sync::Seq && done_here) return true;  // no set can complete now
    if (!done_here) all_latest_done = false;
  }
  return !any_connected || (!s.has_seq_inputs && all_latest_done);
}

void Scheduler::Impl::make_ready(int n) {
  NodeState& s = nodes[n];
  s.queued = true;
  Partition& p = *partitions[s.partition];
  p.ready.push_back(n);
  p.ready_count.store(static_cast<int>(p.ready.size()), std::memory_order_release);
  // The thread publishing in this partition takes the next ready node itself; any other
  // caller (a thread taking inputs for the node it is about to run, another partition, a
  // push) must wake one.
  bool self = publishing && current_partition == s.partition && p.ready.size() == 1;
  bool left_to_cheap_firing = cheap(s) && p.cheap_running > 0;
  if (p.idle > 0 && !self && !left_to_cheap_firing) p.wake.notify_one();
}

// Which ready node (an index into p.ready) the calling thread takes, or -1: see the
// promises above. Two threads that both run cheap firings hand the scheduler's state to
// each other at every step, so the one that finds the other in such a firing goes idle.
int Scheduler::Impl::pick_ready(const Partition& p) const {
  if (p.ready.empty()) return -1;
  if (p.cheap_running == 0) return 0;
  for (std::size_t i = 0; i < p.ready.size(); ++i)
    if (!cheap(nodes[p.ready[i]])) return static_cast<int>(i);
  return -1;
}

void Scheduler::Impl::evaluate(int n) {
  NodeState& s = nodes[n];
  if (s.running || s.queued || s.finished || done) return;
  const bool unwanted = s.out_edges > 0 && s.open_out_edges == 0 && !s.has_taps;
  if (unwanted) {  // every consumer has closed
    s.closing = true;
    return make_ready(n);
  }
  if (s.source) {
    bool capped = (options.max_frames >= 0 && s.next_seq >= options.max_frames) ||
                  (s.end_after >= 0 && s.next_seq >= s.end_after);
    bool fed_out = s.inbox && s.inbox->ended && s.inbox->items.empty();
    if (s.source_ended || stop_requested || capped || fed_out) {
      s.closing = true;
      return make_ready(n);
    }
    if (s.inbox && s.inbox->items.empty()) return;  // the next push evaluates it
    if (!outputs_have_room(s)) return;
    if (s.fps > 0 && now_ns() < s.next_fire) {
      // The partition's timer fires it; a thread asleep without that timer (the source
      // had no room when it went to sleep) is woken to set it.
      Partition& p = *partitions[s.partition];
      if (p.idle > 0 && s.next_fire < p.first_armed()) p.wake.notify_one();
      return;
    }
    return make_ready(n);
  }
  if (!s.has_seq_inputs) {
    bool news = false;
    for (int qi : s.in_queue)
      if (qi >= 0 && !queues[qi].items.empty()) news = true;
    if (news && outputs_have_room(s)) return make_ready(n);
  } else if (align_inputs(s)) {
    if (outputs_have_room(s)) return make_ready(n);
    return;
  }
  if (inputs_ended(s)) {
    s.closing = true;
    make_ready(n);
  }
}

Nanos Scheduler::Impl::next_timer(const Partition& p) {
  Nanos next = kNever;
  for (int n : p.sources) {
    const NodeState& s = nodes[n];
    if (!s.running && !s.queued && !s.finished && s.fps > 0 && outputs_have_room(s)) next = std::min(next, s.next_fire);
  }
  return next;
}

void Scheduler::Impl::take_inputs(NodeState& s) {
  const auto& ins = s.inst->type->spec.inputs;
  s.seq = 0;
  s.capture = kNever;
  bool have_seq = false;
  std::int64_t newest_latest = -1;
  for (std::size_t p = 0; p < ins.size(); ++p) {
    int qi = s.in_queue[p];
    if (qi < 0) {
      s.inputs[p] = Packet();
      continue;
    }
    Queue& q = queues[qi];
    if (ins[p].sync == Sync::Seq) {
      s.inputs[p] = q.items.pop();
      ++q.stats.delivered;
      s.seq = s.inputs[p].seq();
      s.capture = std::min(s.capture, s.inputs[p].capture());
      have_seq = true;
    } else {
      // A Latest input takes the newest; what it replaced unseen is dropped.
      while (q.items.size() > 1) drop(q);
      if (!q.items.empty()) {
        s.sticky[p] = q.items.pop();
        ++q.stats.delivered;
      }
      s.inputs[p] = s.sticky[p];
      if (!s.sticky[p].empty()) newest_latest = std::max(newest_latest, s.sticky[p].seq());
    }
    evaluate(q.producer);  // room freed upstream
  }
  if (!have_seq) {
    s.seq = std::max<std::int64_t>(newest_latest, 0);
    s.capture = kNever;
    for (const Packet& p : s.inputs)
      if (!p.empty()) s.capture = std::min(s.capture, p.capture());
  }
  if (s.capture == kNever) s.capture = now_ns();
}

void Scheduler::Impl::fire(int n) {
  NodeState& s = nodes[n];
  FiringContext ctx(s);
  Nanos start = now_ns();
  bool ok = true;
  try {
    if (s.closing) s.node->close(ctx);
    else s.node->process(ctx);
  } catch (const std::exception& e) {
    ok = false;
    std::lock_guard<std::mutex> lock(mutex);
    if (s.inst->on_error == OnError::Skip && !s.closing) {
      ++s.stats.errors;
    } else {
      fail("node '" + s.inst->id + "' (" + s.inst->type->spec.type + ") failed at seq " +
           std::to_string(s.seq) + (s.closing ? " (in close)" : "") + ": " + e.what());
    }
  }
  Nanos duration = now_ns() - start;
  if (trace) trace->add({n, current_thread, s.seq, start, duration, s.closing});
  std::unique_lock<std::mutex> lock(mutex, std::defer_lock);
  lock_spinning(lock);
  publish(n, duration, ok);
  // Only now: what publish() made ready stays with this thread, which takes it next.
  if (s.firing_cheap) --partitions[s.partition]->cheap_running;
}

void Scheduler::Impl::push(Queue& q, const Packet& p) {
  ++q.stats.pushed;
  if (q.closed) {  // the consumer has closed: counted, never queued
    ++q.stats.dropped;
    ++nodes[q.consumer].stats.dropped;
    return;
  }
  if (q.spec.policy != QueuePolicy::Block)
    while (q.items.size() >= static_cast<std::size_t>(q.spec.capacity)) drop(q);
  // `block` holds back the producer before it fires; a firing that emits several packets
  // may still overfill the queue by those.
  q.items.push(p);
  q.stats.high_water = std::max(q.stats.high_water, q.items.size());
}

void Scheduler::Impl::drop(Queue& q) {
  q.items.pop();
  ++q.stats.dropped;
  ++nodes[q.consumer].stats.dropped;
}

void Scheduler::Impl::record_latency(std::int64_t seq, Nanos ns) {
  LatencySlot& slot = pending_latency[static_cast<std::size_t>(seq) % kLatencySlots];
  if (slot.seq == seq) {
    slot.worst = std::max(slot.worst, ns);
    return;
  }
  if (slot.seq > seq) return;  // a frame counted already (a sink more than kLatencySlots behind)
  if (slot.seq >= 0) latency.add(slot.worst);
  slot = {seq, ns};
}

void Scheduler::Impl::flush_latency() {
  for (LatencySlot& slot : pending_latency)
    if (slot.seq >= 0) {
      latency.add(slot.worst);
      slot = {};
    }
}

void Scheduler::Impl::publish(int n, Nanos duration, bool ok) {
  NodeState& s = nodes[n];
  s.running = false;
  --running_count;
  if (done) return;
  publishing = true;
  bool emitted = false;
  for (std::size_t port = 0; port < s.outputs.size(); ++port) {
    for (Packet& p : s.outputs[port]) {
      emitted = true;
      if (ok) {
        for (int qi : s.out_queues[port]) push(queues[qi], p);
        for (const auto& tap : s.out_taps[port]) tap->offer(p);
      }
      p = Packet();
    }
    s.outputs[port].clear();
  }
  for (Packet& p : s.inputs) p = Packet();
  s.pushed = Packet();
  // A source's last call, which only ends its stream, is not a firing.
  bool fired = !s.closing && (!s.source || emitted || !s.end_requested);
  if (fired) {
    ++s.stats.fired;
    s.stats.process.add(duration);
    // A firing the OS preempted says little about the next: the mean rises by at most 3/8 a
    // firing, so a node turns costly after a few slow firings in a row, not after one.
    s.cost = s.cost < 0 ? duration : s.cost + (std::min(duration, 4 * s.cost + 1000) - s.cost) / 8;
    if (s.sink && !s.source && s.seq >= 0) record_latency(s.seq, now_ns() - s.capture);
  }
  if (s.source && !s.closing) {
    if (ok && emitted) ++s.next_seq;
    frames = std::max(frames, s.next_seq);
    owner.progress_done_.store(frames, std::memory_order_relaxed);
    if (s.end_requested) s.source_ended = true;
    if (s.fps > 0) {
      Nanos period = static_cast<Nanos>(1e9 / s.fps);
      s.next_fire += period;
      if (s.next_fire < now_ns() - period) s.next_fire = now_ns();  // fell behind: no burst
    }
  }
  if (s.closing) {
    finish(n);
  } else {
    // A node other than a source ending the stream (a window closed) stops the run: the
    // sources end and the rest drains.
    if (!s.source && s.end_requested && !stop_requested) {
      stop_requested = true;
      for (std::size_t i = 0; i < nodes.size(); ++i)
        if (nodes[i].source) evaluate(static_cast<int>(i));
    }
    for (const auto& port : s.out_queues)
      for (int qi : port) evaluate(queues[qi].consumer);
    evaluate(n);
  }
  publishing = false;
}

void Scheduler::Impl::finish(int n) {
  NodeState& s = nodes[n];
  s.finished = true;
  ++finished_count;
  if (s.inbox) end_inbox(s);
  for (const auto& port : s.out_taps)
    for (const auto& tap : port) tap->end_of_stream();
  for (const auto& port : s.out_queues)
    for (int qi : port) {
      queues[qi].ended = true;
      evaluate(queues[qi].consumer);
    }
  // Its producers stop waiting on it: what is queued is dropped, so is what comes later.
  for (int qi : s.in_queue) {
    if (qi < 0) continue;
    Queue& q = queues[qi];
    q.closed = true;
    while (!q.items.empty()) drop(q);
    --nodes[q.producer].open_out_edges;
    evaluate(q.producer);
  }
  if (finished_count == static_cast<int>(nodes.size())) {
    done = true;
    ended = now_ns();
    cpu_ended = process_cpu_s();
    flush_latency();
    for (auto& p : partitions) p->wake.notify_all();
    done_cv.notify_all();
  }
}

// Every node is waiting and nothing runs. Either a join waits on one branch while the other
// branch's queue is full (a node upstream emitted less than it took), or a producer is held
// back by a full `block` queue into a Latest input of a join that waits on that producer.
// A join's Latest inputs give up their queues first, losing nothing: the newest packet is
// kept as the input's value and older ones are dropped, as its next firing would. Else the
// oldest packet of the fullest waiting Seq input is dropped. Both count as relieved stalls.
void Scheduler::Impl::resolve_stall() {
  bool absorbed = false;
  for (Queue& q : queues) {
    NodeState& c = nodes[q.consumer];
    if (c.finished || c.queued || c.running || !c.has_seq_inputs || q.items.empty()) continue;
    if (c.inst->type->spec.inputs[q.port].sync != Sync::Latest) continue;
    stalls(runtime_log(), "{} -> {} (latest input), seq {}", q.stats.from, q.stats.to, q.items.back().seq());
    while (q.items.size() > 1) drop(q);
    c.sticky[q.port] = q.items.pop();
    ++q.stats.delivered;
    absorbed = true;
  }
  if (!absorbed) {
    int best = -1;
    std::size_t best_size = 0;
    for (Queue& q : queues) {
      const NodeState& c = nodes[q.consumer];
      if (c.finished || c.queued || c.running) continue;
      if (c.inst->type->spec.inputs[q.port].sync != Sync::Seq) continue;
      if (q.items.size() > best_size) best_size = q.items.size(), best = q.edge;
    }
    if (best < 0) return fail("scheduler stalled with no queue to relieve (a bug in mxr)");
    Queue& q = queues[best];
    stalls(runtime_log(), "{} -> {}, seq {} dropped", q.stats.from, q.stats.to, q.items.front().seq());
    drop(q);
  }
  for (std::size_t n = 0; n < nodes.size(); ++n) evaluate(static_cast<int>(n));
}

// The stream of a fed source is over: what it still holds is dropped (counted), and
// pushers waiting for room return Ended.
void Scheduler::Impl::end_inbox(NodeState& s) {
  Inbox& in = *s.inbox;
  in.ended = true;
  s.stats.dropped += static_cast<std::int64_t>(in.items.size());
  in.items.clear();
  in.room.notify_all();
}

// An idle graph is not stalled while the application may still push or read a tap.
bool Scheduler::Impl::waits_on_outside() const {
  for (const NodeState& s : nodes) {
    if (s.finished) continue;
    if (s.inbox && !s.inbox->ended) return true;
    for (const auto& port : s.out_taps)
      for (const auto& tap : port)
        if (tap->holds_back()) return true;
  }
  return false;
}

void Scheduler::Impl::end_taps() {
  for (NodeState& s : nodes)
    for (const auto& port : s.out_taps)
      for (const auto& tap : port) tap->end_of_stream();
}

void Scheduler::Impl::fail(std::string message) {
  if (failure.empty()) failure = std::move(message);
  done = true;
  ended = now_ns();
  cpu_ended = process_cpu_s();
  flush_latency();
  end_taps();
  for (NodeState& s : nodes)
    if (s.inbox) end_inbox(s);
  for (auto& p : partitions) p->wake.notify_all();
  done_cv.notify_all();
}

void Scheduler::Impl::worker(int partition, int thread_index, int slot) {
  current_partition = partition;
  current_thread = thread_index;
  Partition& p = *partitions[partition];
  partition_threads = p.spec.main_thread ? 1 : p.spec.threads;
  // The main-thread partition runs on the caller's thread, which is its own again after.
  struct Leave {
    ~Leave() { partition_threads = 0; }
  } leave;
  std::unique_lock<std::mutex> lock(mutex);
  // Since this thread last found work: how long it may spin for more, and whether it has.
  Nanos spin_deadline = 0;
  bool spun = false;
  while (!done) {
    if (int pick = pick_ready(p); pick >= 0) {
      spin_deadline = 0;
      spun = false;
      int n = p.ready[pick];
      if (pick == 0) p.ready.pop_front();
      else p.ready.erase(p.ready.begin() + pick);
      p.ready_count.store(static_cast<int>(p.ready.size()), std::memory_order_relaxed);
      NodeState& s = nodes[n];
      s.queued = false;
      // A lossy queue may have replaced a packet of the matched set since it was found.
      if (!s.source && !s.closing && s.has_seq_inputs && !align_inputs(s)) {
        evaluate(n);
        continue;
      }
      // A stop may have emptied a fed source's inbox since it was made ready: it closes.
      if (s.inbox && !s.closing && s.inbox->items.empty()) {
        evaluate(n);
        continue;
      }
      s.running = true;
      ++running_count;
      s.firing_cheap = cheap(s);
      if (s.firing_cheap) ++p.cheap_running;
      else if (p.idle > 0 && !p.ready.empty()) p.wake.notify_one();
      s.end_requested = false;
      if (s.inbox && !s.closing) {
        s.pushed = s.inbox->items.pop();
        s.seq = s.pushed.seq();
        s.capture = s.pushed.capture();
        s.inbox->room.notify_one();
      } else if (s.source && !s.closing) {
        s.seq = s.next_seq;
        s.capture = now_ns();
        if (s.fps > 0 && s.next_fire == 0) s.next_fire = s.capture;
      } else if (!s.closing) {
        take_inputs(s);
      }
      lock.unlock();
      fire(n);  // publishes under the lock
      lock_spinning(lock);
      continue;
    }
    // Nothing this thread may take: spin briefly for a change on the ready list (work, or a
    // cheap firing that ended) before the checks below and sleep.
    if (!spun) {
      const int seen = static_cast<int>(p.ready.size());
      lock.unlock();
      spun = !spin_while([&] { return p.ready_count.load(std::memory_order_acquire) == seen; }, spin_deadline);
      lock_spinning(lock);
      continue;
    }
    spin_deadline = 0;
    spun = false;
    // Sources waiting for their time.
    for (int n : p.sources) evaluate(n);
    if (pick_ready(p) >= 0) continue;
    bool all_idle = running_count == 0;
    for (auto& other : partitions) all_idle = all_idle && other->ready.empty();
    Nanos timer = kNever;
    for (auto& other : partitions) timer = std::min(timer, next_timer(*other));
    if (all_idle && timer == kNever && !done && !waits_on_outside()) {
      // A tap's reader may have freed room since the sources were evaluated above, its wake
      // still waiting for this lock. Readers only free room, so a tap found not holding back
      // stays so: evaluated again now, the node it held back is ready, and nothing stalled.
      for (int n = 0; n < static_cast<int>(nodes.size()); ++n) evaluate(n);
      bool any_ready = false;
      for (auto& other : partitions) any_ready = any_ready || !other->ready.empty();
      if (!any_ready) resolve_stall();
      continue;
    }
    ++p.idle;
    if (Nanos mine = next_timer(p); mine == kNever) {
      p.wake.wait(lock);
    } else {
      p.armed[slot] = mine;
      p.wake.wait_until(lock, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(mine)));
      p.armed[slot] = kNever;
    }
    --p.idle;
    ++wakeups;
  }
}

void Scheduler::Impl::run() {
  {
    std::lock_guard<std::mutex> lock(mutex);
    started = now_ns();
    cpu_started = cpu_ended = process_cpu_s();
    if (trace) trace->set_origin(started);
    if (nodes.empty()) {
      done = true;
      ended = started;
    }
    for (std::size_t n = 0; n < nodes.size(); ++n) evaluate(static_cast<int>(n));
  }
  std::vector<std::thread> threads;
  int main_partition = -1, thread_index = 1;
  for (std::size_t i = 0; i < partitions.size(); ++i) {
    if (partitions[i]->spec.main_thread) {
      main_partition = static_cast<int>(i);
      continue;
    }
    for (int t = 0; t < partitions[i]->spec.threads; ++t)
      threads.emplace_back([this, i, t, id = thread_index++] { worker(static_cast<int>(i), id, t); });
  }
  if (main_partition >= 0) {
    worker(main_partition, 0, 0);
  } else {
    std::unique_lock<std::mutex> lock(mutex);
    done_cv.wait(lock, [&] { return done; });
  }
  for (auto& t : threads) t.join();
  stale_drops.summary(runtime_log());
  stalls.summary(runtime_log());
  if (trace) trace->finish();
  if (!failure.empty()) throw Error(failure);
}

Scheduler::Scheduler(const Graph& graph, RunOptions options)
    : impl_(std::make_unique<Impl>(graph, options, *this)) {
  impl_->build();
}

Scheduler::~Scheduler() = default;

void Scheduler::open() { impl_->open_all(); }

void Scheduler::run() { impl_->run(); }

void Scheduler::request_stop() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->stop_requested = true;
  for (auto& s : impl_->nodes) {
    if (s.inbox && !s.inbox->ended) impl_->end_inbox(s);
    for (const auto& port : s.out_taps)
      for (const auto& tap : port) tap->release();
  }
  // Every node: those a released tap held back may fire again.
  for (int n = 0; n < static_cast<int>(impl_->nodes.size()); ++n) impl_->evaluate(n);
  for (auto& p : impl_->partitions) p->wake.notify_all();
}

std::shared_ptr<Tap> Scheduler::tap(Endpoint output, QueueSpec spec) {
  Impl& impl = *impl_;
  if (output.node < 0 || output.node >= static_cast<int>(impl.nodes.size()) || output.port < 0 ||
      output.port >= static_cast<int>(impl.nodes[output.node].out_taps.size()))
    throw Error("tap: no such output port");
  if (spec.capacity < 1) throw Error("tap on " + impl.graph.port_name(output, true) + ": capacity must be >= 1");
  if (spec.policy == QueuePolicy::Latest) spec.capacity = 1;
  auto wake = [waker = impl.waker, node = output.node] {
    std::lock_guard<std::mutex> guard(waker->mutex);
    if (!waker->impl) return;
    std::unique_lock<std::mutex> lock(waker->impl->mutex);
    waker->impl->evaluate(node);
  };
  auto tap = std::make_shared<Tap>(impl.graph.port_name(output, true), spec, std::move(wake));
  std::lock_guard<std::mutex> lock(impl.mutex);
  impl.nodes[output.node].out_taps[output.port].push_back(tap);
  impl.nodes[output.node].has_taps = true;
  return tap;
}

PushResult Scheduler::push(int node, Packet packet, std::chrono::nanoseconds timeout) {
  Impl& impl = *impl_;
  if (node < 0 || node >= static_cast<int>(impl.nodes.size())) throw Error("push: no such node");
  Impl::NodeState& s = impl.nodes[node];
  const std::string who = "node '" + s.inst->id + "' (" + s.inst->type->spec.type + ")";
  if (!s.inbox) throw Error(who + " is not fed from outside (push into a source.push node)");
  if (packet.empty()) throw Error(who + ": pushed an empty packet");
  if (s.inbox->check)
    if (std::string problem = s.inbox->check(packet); !problem.empty()) throw Error(who + ": " + problem);
  auto until = deadline(timeout);
  std::unique_lock<std::mutex> lock(impl.mutex);
  Impl::Inbox& in = *s.inbox;
  if (in.ended || impl.done) return PushResult::Ended;
  std::int64_t seq = packet.seq() < 0 ? in.last_seq + 1 : packet.seq();
  if (seq <= in.last_seq)
    throw Error(who + ": pushed seq " + std::to_string(seq) + " after seq " + std::to_string(in.last_seq) +
                " (seqs must increase)");
  const auto cap = static_cast<std::size_t>(in.spec.capacity);
  if (in.spec.policy == QueuePolicy::Block) {
    if (!in.room.wait_until(lock, until, [&] { return in.items.size() < cap || in.ended || impl.done; }))
      return PushResult::Timeout;
    if (in.ended || impl.done) return PushResult::Ended;
  }
  while (in.items.size() >= cap) {
    in.items.pop();
    ++s.stats.dropped;
  }
  in.last_seq = seq;
  in.items.push(packet.restamped(seq, packet.capture() == 0 ? now_ns() : packet.capture()));
  impl.evaluate(node);
  return PushResult::Pushed;
}

void Scheduler::end_stream(int node) {
  Impl& impl = *impl_;
  if (node < 0 || node >= static_cast<int>(impl.nodes.size())) throw Error("end_stream: no such node");
  Impl::NodeState& s = impl.nodes[node];
  if (!s.inbox)
    throw Error("node '" + s.inst->id + "' (" + s.inst->type->spec.type + ") is not fed from outside");
  std::lock_guard<std::mutex> lock(impl.mutex);
  s.inbox->ended = true;  // what it holds is still emitted; then it closes
  s.inbox->room.notify_all();
  impl.evaluate(node);
}

RunStats Scheduler::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  RunStats r;
  r.frames = impl_->frames;
  Nanos end = impl_->ended ? impl_->ended : now_ns();
  r.wall_s = impl_->started ? static_cast<double>(end - impl_->started) / 1e9 : 0;
  if (impl_->started) r.cpu_s = (impl_->ended ? impl_->cpu_ended : process_cpu_s()) - impl_->cpu_started;
  r.peak_rss_kb = process_peak_rss_kb();
  r.wakeups = impl_->wakeups;
  for (const auto& s : impl_->nodes) r.nodes.push_back(s.stats);
  for (const auto& q : impl_->queues) {
    r.edges.push_back(q.stats);
    r.edges.back().queued = q.items.size();
  }
  r.latency = impl_->latency;
  for (const auto& slot : impl_->pending_latency)
    if (slot.seq >= 0) r.latency.add(slot.worst);
  return r;
}

}  // namespace mxr
