// A plugin for tests/cli/test_plugins.cpp: plugin_test.square, int -> its square. Built
// twice (mxr_test_square and mxr_test_square_twin) for the clash between two plugins.
#include "runtime/plugin.hpp"

namespace {

class Square : public mxr::Node {
 public:
  static constexpr mxr::In<std::int64_t> kIn{0, "in"};
  static constexpr mxr::Out<std::int64_t> kOut{0, "out"};
  static mxr::NodeSpec spec() {
    return mxr::NodeSpec("plugin_test.square", "Squares an integer")
        .input(kIn, "int", "x")
        .output(kOut, "int", "x * x");
  }
  void process(mxr::Context& ctx) override {
    const std::int64_t x = ctx.in(kIn);
    ctx.emit(kOut, x * x);
  }
};

}  // namespace

MXR_PLUGIN(registry) { registry.add<Square>(); }
