// A plugin that registers a type mxr already has (util.passthrough): a load error.
#include "runtime/plugin.hpp"

namespace {

class Passthrough : public mxr::Node {
 public:
  static constexpr mxr::In<mxr::Packet> kIn{0, "in"};
  static constexpr mxr::Out<mxr::Packet> kOut{0, "out"};
  static mxr::NodeSpec spec() {
    return mxr::NodeSpec("util.passthrough", "A second util.passthrough")
        .input(kIn, "any", "anything")
        .output(kOut, "any", "the same");
  }
  void process(mxr::Context& ctx) override { ctx.emit(kOut, *ctx.get(kIn)); }
};

}  // namespace

MXR_PLUGIN(registry) { registry.add<Passthrough>(); }
