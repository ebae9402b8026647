// A plugin for tests/cli/test_plugins.cpp: plugin_test.square, int -> its square plus the
// param `plus` (a typed handle, registered in the plugin's own static init). Built
// twice (mxr_test_square and mxr_test_square_twin) for the clash between two plugins.
#include "runtime/plugin.hpp"

namespace {

class Square : public mxr::NodeBase<Square> {
 public:
  static constexpr mxr::In<std::int64_t> kIn{0, "in"};
  static constexpr mxr::Out<std::int64_t> kOut{0, "out"};
  static inline const Param<std::int64_t> kPlus{"plus"};
  static mxr::NodeSpec spec() {
    return mxr::NodeSpec("plugin_test.square", "Squares an integer")
        .input(kIn, "int", "x")
        .output(kOut, "int", "x * x + plus")
        .param(kPlus, 0, "added to the square");
  }
  void open(const mxr::Params& params, mxr::OpenContext&) override { plus_ = params.get(kPlus); }
  void process(mxr::Context& ctx) override {
    const std::int64_t x = ctx.in(kIn);
    ctx.emit(kOut, x * x + plus_);
  }

 private:
  std::int64_t plus_ = 0;
};

}  // namespace

MXR_PLUGIN(registry) { registry.add<Square>(); }
