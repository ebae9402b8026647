// Utilities on any port type: passthrough and delay.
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

}  // namespace

void register_util_nodes(Registry& registry) {
  registry.add<Passthrough>();
  registry.add<Delay>();
}

}  // namespace mxr
