// Utilities on any port type: passthrough, delay and fault injection.
#include <chrono>
#include <random>
#include <thread>

#include "nodes/register_all.hpp"

namespace mxr {
namespace {

// util.passthrough: forwards each packet as it is (same value, seq and capture time).
class Passthrough : public Node {
 public:
  static constexpr In<Packet> kIn{0, "in"};
  static constexpr Out<Packet> kOut{0, "out"};
  static NodeSpec spec() {
    return NodeSpec("util.passthrough", "Forwards its input unchanged")
        .input(kIn, kAnyType, "anything")
        .output(kOut, kAnyType, "the same packets");
  }
  void process(Context& ctx) override { ctx.emit(kOut, *ctx.get(kIn)); }
};

// util.delay: the packet of frame n comes out as frame n + frames, so a node can meet
// the previous frame's result. The one node a cycle may pass through.
class Delay : public NodeBase<Delay> {
 public:
  static constexpr In<Packet> kIn{0, "in"};
  static constexpr Out<Packet> kOut{0, "out"};
  static inline const Param<std::int64_t> kFrames{"frames"};
  static NodeSpec spec() {
    return NodeSpec("util.delay", "Re-stamps packets `frames` frames later; may close a cycle")
        .input(kIn, kAnyType, "anything")
        .output(kOut, kAnyType, "the same values, seq + frames")
        .param(kFrames, 1, "how many frames later").range(1, 1000)
        .is_delay();
  }
  void open(const Params& p, OpenContext&) override { frames_ = p.get(kFrames); }
  void process(Context& ctx) override {
    const Packet& p = *ctx.get(kIn);
    ctx.emit(kOut, p.restamped(p.seq() + frames_, p.capture()));
  }

 private:
  std::int64_t frames_ = 1;
};

// util.fault: forwards its input like util.passthrough, and misbehaves on purpose, to test
// how a graph (and the scheduler) copes: it throws at one seq or at random, costs time on
// every packet, or stalls once. Pair it with `on_error: skip` to test skipping.
class Fault : public NodeBase<Fault> {
 public:
  static constexpr In<Packet> kIn{0, "in"};
  static constexpr Out<Packet> kOut{0, "out"};
  static inline const Param<std::int64_t> kThrowAt{"throw_at"}, kSleepUs{"sleep_us"}, kBusyUs{"busy_us"},
      kStallAt{"stall_at"}, kStallMs{"stall_ms"}, kSeed{"seed"};
  static inline const Param<double> kThrowP{"throw_p"};
  static NodeSpec spec() {
    return NodeSpec("util.fault", "Forwards its input, throwing, sleeping or stalling on purpose (fault injection)")
        .input(kIn, kAnyType, "anything")
        .output(kOut, kAnyType, "the same packets, when it does not fail")
        .param(kThrowAt, -1, "throw when processing this seq; -1 = never").range(-1, std::nullopt)
        .param(kThrowP, 0.0, "probability of throwing on each packet").range(0, 1)
        .param(kSleepUs, 0, "time each packet costs, slept").range(0, 60'000'000).unit("us")
        .param(kBusyUs, 0, "time each packet costs, spent computing").range(0, 60'000'000).unit("us")
        .param(kStallAt, -1, "stall once, at this seq; -1 = never").range(-1, std::nullopt)
        .param(kStallMs, 1000, "how long the stall lasts").range(0, 3'600'000).unit("ms")
        .param(kSeed, 0, "seed of the random throws, so a run can be repeated");
  }
  void open(const Params& p, OpenContext&) override {
    throw_at_ = p.get(kThrowAt);
    throw_p_ = p.get(kThrowP);
    sleep_ = std::chrono::microseconds(p.get(kSleepUs));
    busy_ = std::chrono::microseconds(p.get(kBusyUs));
    stall_at_ = p.get(kStallAt);
    stall_ = std::chrono::milliseconds(p.get(kStallMs));
    random_.seed(static_cast<std::uint64_t>(p.get(kSeed)));
  }
  void process(Context& ctx) override {
    const std::int64_t seq = ctx.seq();
    if (seq == stall_at_) std::this_thread::sleep_for(stall_);
    if (sleep_.count() > 0) std::this_thread::sleep_for(sleep_);
    if (busy_.count() > 0) spin(busy_);
    if (seq == throw_at_) throw Error("util.fault: throw_at " + std::to_string(seq));
    if (throw_p_ > 0 && std::uniform_real_distribution<double>(0, 1)(random_) < throw_p_)
      throw Error("util.fault: random throw (throw_p " + std::to_string(throw_p_) + ") at seq " + std::to_string(seq));
    ctx.emit(kOut, *ctx.get(kIn));
  }

 private:
  // Work that occupies the core, unlike a sleep: what a real node's cost does to the others.
  static void spin(std::chrono::microseconds d) {
    auto until = std::chrono::steady_clock::now() + d;
    while (std::chrono::steady_clock::now() < until) {
    }
  }

  std::int64_t throw_at_ = -1, stall_at_ = -1;
  double throw_p_ = 0;
  std::chrono::microseconds sleep_{0}, busy_{0};
  std::chrono::milliseconds stall_{0};
  std::mt19937_64 random_;
};

}  // namespace

void register_util_nodes(Registry& registry) {
  registry.add<Passthrough>();
  registry.add<Delay>();
  registry.add<Fault>();
}

}  // namespace mxr
