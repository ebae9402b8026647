#include "tests/runtime/test_nodes.hpp"

#include <chrono>
#include <random>
#include <atomic>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <thread>

#include "nodes/register_all.hpp"
#include "nodes/types.hpp"

namespace mxr::testing {

Recorder& Recorder::get() {
  static Recorder r;
  return r;
}

void Recorder::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  by_id_.clear();
}

Recorded Recorder::at(const std::string& id) {
  std::lock_guard<std::mutex> lock(mutex_);
  return by_id_[id];
}

void Recorder::with(const std::string& id, const std::function<void(Recorded&)>& f) {
  std::lock_guard<std::mutex> lock(mutex_);
  f(by_id_[id]);
}

namespace {

using Int = std::int64_t;

// test.burst: each firing emits `burst` packets with consecutive seqs, `firings` times.
class Burst : public NodeBase<Burst> {
 public:
  static constexpr Out<Int> kOut{0, "out"};
  static inline const Param<Int> kBurst{"burst"}, kFirings{"firings"};
  static NodeSpec spec() {
    return NodeSpec("test.burst", "emits bursts of ints with consecutive seqs")
        .output(kOut, "int", "values = seqs")
        .param(kBurst, 1, "packets per firing")
        .param(kFirings, 1, "firings before end of stream");
  }
  void open(const Params& p, OpenContext&) override {
    burst_ = p.get(kBurst);
    firings_ = p.get(kFirings);
  }
  void process(Context& ctx) override {
    if (fired_ == firings_) return ctx.end_of_stream();
    for (Int i = 0; i < burst_; ++i) {
      Int seq = fired_ * burst_ + i;
      ctx.emit_packet(kOut.index, Packet::make<Int>(seq, seq, ctx.capture()));
    }
    ++fired_;
  }

 private:
  Int burst_ = 1, firings_ = 1, fired_ = 0;
};

// test.outputs: a source of `count` firings with two outputs; each firing records which
// of them it was told are read (bit 0: a, bit 1: b) and emits on both.
class Outputs : public NodeBase<Outputs> {
 public:
  static constexpr Out<Int> kA{0, "a"}, kB{1, "b"};
  static inline const Param<Int> kCount{"count"};
  static NodeSpec spec() {
    return NodeSpec("test.outputs", "records which of its outputs are read")
        .output(kA, "int", "seqs")
        .output(kB, "int", "seqs")
        .param(kCount, 3, "firings");
  }
  void open(const Params& p, OpenContext& ctx) override {
    id_ = ctx.node_id();
    ctx.end_after(p.get(kCount));
  }
  void process(Context& ctx) override {
    const Int read = (ctx.connected(kA) ? 1 : 0) | (ctx.connected(kB) ? 2 : 0);
    Recorder::get().with(id_, [&](Recorded& r) { r.values.push_back(read); });
    ctx.emit(kA, ctx.seq());
    ctx.emit(kB, ctx.seq());
  }

 private:
  std::string id_;
};

// test.record: records seqs, values and threads of int packets.
class Record : public Node {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static NodeSpec spec() {
    return NodeSpec("test.record", "records what it receives").input(kIn, "int", "values");
  }
  void open(const Params&, OpenContext& ctx) override {
    id_ = ctx.node_id();
    Recorder::get().with(id_, [](Recorded& r) { r.opened_on = std::this_thread::get_id(); });
  }
  void process(Context& ctx) override {
    Int v = ctx.in(kIn);
    Int seq = ctx.seq();
    Recorder::get().with(id_, [&](Recorded& r) {
      r.seqs.push_back(seq);
      r.values.push_back(v);
      r.threads.push_back(std::this_thread::get_id());
    });
  }
  void close(Context&) override {
    Recorder::get().with(id_, [](Recorded& r) { r.closed = true; });
  }

 private:
  std::string id_;
};

// test.latest_record: like test.record, through a Latest input.
class LatestRecord : public Node {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static NodeSpec spec() {
    return NodeSpec("test.latest_record", "records the newest value").latest_input(kIn, "int", "values");
  }
  void open(const Params&, OpenContext& ctx) override { id_ = ctx.node_id(); }
  void process(Context& ctx) override {
    const Int* v = ctx.get(kIn);
    Int seq = ctx.seq();
    Recorder::get().with(id_, [&](Recorded& r) {
      r.seqs.push_back(seq);
      r.values.push_back(v ? *v : -1);
    });
  }

 private:
  std::string id_;
};

// test.mat_record: records the data pointer of each image, to prove no copies.
class MatRecord : public Node {
 public:
  static constexpr In<cv::Mat> kIn{0, "image"};
  static NodeSpec spec() {
    return NodeSpec("test.mat_record", "records image data pointers").input(kIn, "image.bgr8", "images");
  }
  void open(const Params&, OpenContext& ctx) override { id_ = ctx.node_id(); }
  void process(Context& ctx) override {
    const void* data = ctx.in(kIn).data;
    Int seq = ctx.seq();
    Recorder::get().with(id_, [&](Recorded& r) {
      r.seqs.push_back(seq);
      r.data.push_back(data);
    });
  }

 private:
  std::string id_;
};

// test.parallel_for: each firing runs a cv::parallel_for_ of 64 stripes of ~50 us each (long
// enough for OpenCV's pool to take some), recording the firing's thread first, then the
// thread of every stripe.
class ParallelFor : public Node {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static NodeSpec spec() {
    return NodeSpec("test.parallel_for", "records the threads of a cv::parallel_for_").input(kIn, "int", "any");
  }
  void open(const Params&, OpenContext& ctx) override { id_ = ctx.node_id(); }
  void process(Context& ctx) override {
    std::vector<std::thread::id> threads(65);
    threads[0] = std::this_thread::get_id();
    cv::parallel_for_(cv::Range(0, 64), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(50);
        while (std::chrono::steady_clock::now() < until) {
        }
        threads[i + 1] = std::this_thread::get_id();
      }
    });
    Int seq = ctx.seq();
    Recorder::get().with(id_, [&](Recorded& r) {
      r.seqs.push_back(seq);
      r.threads.insert(r.threads.end(), threads.begin(), threads.end());
    });
  }

 private:
  std::string id_;
};

// test.add: a + b, a two-input join.
class Add : public Node {
 public:
  static constexpr In<Int> kA{0, "a"};
  static constexpr In<Int> kB{1, "b"};
  static constexpr Out<Int> kSum{0, "sum"};
  static NodeSpec spec() {
    return NodeSpec("test.add", "a + b")
        .input(kA, "int", "a")
        .input(kB, "int", "b")
        .output(kSum, "int", "a + b");
  }
  void process(Context& ctx) override { ctx.emit(kSum, ctx.in(kA) + ctx.in(kB)); }
};

// test.filter: drops the packets whose seq is a multiple of `every`; may sleep.
class Filter : public NodeBase<Filter> {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static constexpr Out<Int> kOut{0, "out"};
  static inline const Param<Int> kEvery{"every"}, kSleepUs{"sleep_us"};
  static NodeSpec spec() {
    return NodeSpec("test.filter", "passes ints except every n-th; optionally slow")
        .input(kIn, "int", "in")
        .output(kOut, "int", "out")
        .param(kEvery, 0, "drop seqs that are multiples of this; 0 = none")
        .param(kSleepUs, 0, "sleep per firing");
  }
  void open(const Params& p, OpenContext&) override {
    every_ = p.get(kEvery);
    sleep_ = p.get(kSleepUs);
  }
  void process(Context& ctx) override {
    if (sleep_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(sleep_));
    if (every_ > 0 && ctx.seq() % every_ == 0) return;
    ctx.emit(kOut, ctx.in(kIn));
  }

 private:
  Int every_ = 0, sleep_ = 0;
};

// test.throw: throws at seq `at`.
class Throw : public NodeBase<Throw> {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static constexpr Out<Int> kOut{0, "out"};
  static inline const Param<Int> kAt{"at"};
  static NodeSpec spec() {
    return NodeSpec("test.throw", "fails at one seq")
        .input(kIn, "int", "in")
        .output(kOut, "int", "out")
        .param(kAt, 3, "the seq to fail at");
  }
  void open(const Params& p, OpenContext&) override { at_ = p.get(kAt); }
  void process(Context& ctx) override {
    if (ctx.seq() == at_) throw Error("bad frame");
    ctx.emit(kOut, ctx.in(kIn));
  }

 private:
  Int at_ = 3;
};

// test.stopper: a sink that asks for the end of the run at seq `at` (as a closed window does).
class Stopper : public NodeBase<Stopper> {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static inline const Param<Int> kAt{"at"};
  static NodeSpec spec() {
    return NodeSpec("test.stopper", "ends the run at one seq")
        .input(kIn, "int", "in")
        .param(kAt, 5, "the seq at which to end the run");
  }
  void open(const Params& p, OpenContext& ctx) override {
    at_ = p.get(kAt);
    id_ = ctx.node_id();
  }
  void process(Context& ctx) override {
    Int seq = ctx.seq();
    Recorder::get().with(id_, [&](Recorded& r) { r.seqs.push_back(seq); });
    if (seq == at_) ctx.end_of_stream();
  }
  void close(Context&) override {
    Recorder::get().with(id_, [](Recorded& r) { r.closed = true; });
  }

 private:
  Int at_ = 5;
  std::string id_;
};

// test.slow: forwards ints after sleeping; records each firing's span (steady clock), so
// a test can see which firings of two nodes ran at the same time.
class Slow : public NodeBase<Slow> {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static constexpr Out<Int> kOut{0, "out"};
  static inline const Param<Int> kSleepUs{"sleep_us"};
  static NodeSpec spec() {
    return NodeSpec("test.slow", "forwards ints after a sleep, recording when it ran")
        .input(kIn, "int", "in")
        .output(kOut, "int", "out")
        .param(kSleepUs, 1000, "sleep per firing");
  }
  void open(const Params& p, OpenContext& ctx) override {
    sleep_ = p.get(kSleepUs);
    id_ = ctx.node_id();
  }
  void process(Context& ctx) override {
    auto start = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(std::chrono::microseconds(sleep_));
    auto end = std::chrono::steady_clock::now();
    Recorder::get().with(id_, [&](Recorded& r) { r.spans.emplace_back(start, end); });
    ctx.emit(kOut, ctx.in(kIn));
  }

 private:
  Int sleep_ = 0;
  std::string id_;
};

// The test.probe* nodes check, from inside, what the scheduler promises every node: one
// open() and one close(), never two firings at once, seqs that increase on every Seq
// input (and never go back on a Latest one). What they see goes to the Recorder.
class Probe {
 protected:
  void probe_open(const OpenContext& ctx, std::size_t inputs) {
    id_ = ctx.node_id();
    last_.assign(inputs, -1);
    Recorder::get().with(id_, [](Recorded& r) { ++r.opens; });
  }
  void violation(const std::string& what) {
    Recorder::get().with(id_, [&](Recorded& r) { r.violations.push_back(what); });
  }
  // Checks one input's seq; Latest inputs may repeat the newest packet.
  void check_seq(std::size_t port, std::int64_t seq, bool latest) {
    if (seq < last_[port] || (!latest && seq == last_[port]))
      violation("input #" + std::to_string(port) + ": seq " + std::to_string(seq) + " after " +
                std::to_string(last_[port]));
    last_[port] = seq;
  }
  void enter() {
    if (busy_.exchange(true)) violation("two firings at once");
  }
  void leave() { busy_.store(false); }
  void record(std::int64_t seq, std::int64_t value) {
    Recorder::get().with(id_, [&](Recorded& r) {
      r.seqs.push_back(seq);
      r.values.push_back(value);
    });
  }
  void probe_close() {
    Recorder::get().with(id_, [](Recorded& r) {
      ++r.closes;
      r.closed = true;
    });
  }
  static void spin(std::int64_t us) {
    auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(us);
    while (std::chrono::steady_clock::now() < until) {
    }
  }

  std::string id_;

 private:
  std::vector<std::int64_t> last_;
  std::atomic<bool> busy_{false};
};

// test.probe_source: emits 0, 1, ... count-1 (value = seq), optionally paced.
class ProbeSource : public NodeBase<ProbeSource>, Probe {
 public:
  static constexpr Out<Int> kOut{0, "out"};
  static inline const Param<Int> kCount{"count"};
  static inline const Param<double> kFps{"fps"};
  static NodeSpec spec() {
    return NodeSpec("test.probe_source", "a checked source of ints")
        .output(kOut, "int", "value = seq")
        .param(kCount, 10, "packets; -1 = endless")
        .param(kFps, 0.0, "pace; 0 = as fast as taken");
  }
  void open(const Params& p, OpenContext& ctx) override {
    probe_open(ctx, 0);
    count_ = p.get(kCount);
    ctx.set_fps(p.get(kFps));
    ctx.set_length(count_);
  }
  void process(Context& ctx) override {
    enter();
    if (count_ >= 0 && ctx.seq() >= count_) {
      ctx.end_of_stream();
    } else {
      record(ctx.seq(), ctx.seq());
      ctx.emit(kOut, ctx.seq());
    }
    leave();
  }
  void close(Context&) override { probe_close(); }

 private:
  Int count_ = 0;
};

// test.probe: joins up to four Seq inputs (a required) and one Latest input, emits the
// sum; may cost time and fail at random.
class ProbeNode : public NodeBase<ProbeNode>, Probe {
 public:
  static constexpr In<Int> kA{0, "a"};
  static constexpr In<Int> kB{1, "b"};
  static constexpr In<Int> kC{2, "c"};
  static constexpr In<Int> kD{3, "d"};
  static constexpr In<Int> kL{4, "l"};
  static constexpr Out<Int> kOut{0, "out"};
  static inline const Param<Int> kCostUs{"cost_us"}, kSeed{"seed"};
  static inline const Param<double> kThrowP{"throw_p"};
  static NodeSpec spec() {
    return NodeSpec("test.probe", "a checked join of ints")
        .input(kA, "int", "a")
        .optional_input(kB, "int", "b")
        .optional_input(kC, "int", "c")
        .optional_input(kD, "int", "d")
        .latest_input(kL, "int", "the newest value")
        .output(kOut, "int", "the sum")
        .param(kCostUs, 0, "busy time per firing")
        .param(kThrowP, 0.0, "probability of throwing per firing")
        .param(kSeed, 0, "seed of the throws");
  }
  void open(const Params& p, OpenContext& ctx) override {
    probe_open(ctx, 5);
    cost_ = p.get(kCostUs);
    throw_p_ = p.get(kThrowP);
    random_.seed(static_cast<std::uint64_t>(p.get(kSeed)));
  }
  void process(Context& ctx) override {
    enter();
    Int sum = 0;
    for (In<Int> port : {kA, kB, kC, kD, kL})
      if (const Packet* packet = ctx.packet(port.index)) {
        check_seq(static_cast<std::size_t>(port.index), packet->seq(), port.index == kL.index);
        if (port.index != kL.index && packet->seq() != ctx.seq())
          violation("input " + std::string(port.name) + " has seq " + std::to_string(packet->seq()) +
                    " in a firing of seq " + std::to_string(ctx.seq()));
        // Joins behind delay cycles add up sums of sums: wrap (unsigned), never overflow.
        sum = static_cast<Int>(static_cast<std::uint64_t>(sum) + static_cast<std::uint64_t>(packet->get<Int>()));
      }
    if (cost_ > 0) spin(cost_);
    bool fail = throw_p_ > 0 && std::uniform_real_distribution<double>(0, 1)(random_) < throw_p_;
    if (!fail) {
      record(ctx.seq(), sum);
      ctx.emit(kOut, sum);
    }
    leave();
    if (fail) throw Error("probe failure");
  }
  void close(Context&) override { probe_close(); }

 private:
  Int cost_ = 0;
  double throw_p_ = 0;
  std::mt19937_64 random_;
};

// test.probe_sink: records what reaches it.
class ProbeSink : public NodeBase<ProbeSink>, Probe {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static NodeSpec spec() { return NodeSpec("test.probe_sink", "a checked sink").input(kIn, "int", "values"); }
  void open(const Params&, OpenContext& ctx) override { probe_open(ctx, 1); }
  void process(Context& ctx) override {
    enter();
    check_seq(0, ctx.seq(), false);
    record(ctx.seq(), ctx.in(kIn));
    leave();
  }
  void close(Context&) override { probe_close(); }
};

}  // namespace

const Registry& test_registry() {
  static const Registry registry = [] {
    Registry r;
    register_vision_types(r.port_types());
    register_io_nodes(r);
    register_util_nodes(r);
    r.add<Burst>();
    r.add<Outputs>();
    r.add<Record>();
    r.add<LatestRecord>();
    r.add<MatRecord>();
    r.add<ParallelFor>();
    r.add<Add>();
    r.add<Filter>();
    r.add<Throw>();
    r.add<Stopper>();
    r.add<Slow>();
    r.add<ProbeSource>();
    r.add<ProbeNode>();
    r.add<ProbeSink>();
    return r;
  }();
  return registry;
}

}  // namespace mxr::testing
