#include "tests/runtime/test_nodes.hpp"

#include <chrono>
#include <opencv2/core.hpp>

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

// test.record: records seqs, values and threads of int packets.
class Record : public Node {
 public:
  static constexpr In<Int> kIn{0, "in"};
  static NodeSpec spec() {
    return NodeSpec("test.record", "records what it receives").input(kIn, "int", "values");
  }
  void open(const Params&, OpenContext& ctx) override { id_ = ctx.node_id(); }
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

}  // namespace

const Registry& test_registry() {
  static const Registry registry = [] {
    Registry r;
    register_vision_types(r.port_types());
    register_io_nodes(r);
    register_util_nodes(r);
    r.add<Burst>();
    r.add<Record>();
    r.add<LatestRecord>();
    r.add<MatRecord>();
    r.add<Add>();
    r.add<Filter>();
    r.add<Throw>();
    r.add<Stopper>();
    return r;
  }();
  return registry;
}

}  // namespace mxr::testing
