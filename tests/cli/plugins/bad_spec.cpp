// A plugin whose node names a port type nobody registered: its registration throws.
#include "runtime/plugin.hpp"

namespace {

class Bad : public mxr::Node {
 public:
  static constexpr mxr::In<std::int64_t> kIn{0, "in"};
  static mxr::NodeSpec spec() {
    return mxr::NodeSpec("plugin_test.bad", "Takes a port type that does not exist").input(kIn, "no.such", "x");
  }
  void process(mxr::Context&) override {}
};

}  // namespace

MXR_PLUGIN(registry) { registry.add<Bad>(); }
