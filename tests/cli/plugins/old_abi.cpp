// A plugin built against another mxr ABI version: exports the two functions by hand, as
// MXR_PLUGIN would have with an older header.
#include "runtime/plugin.hpp"

extern "C" int mxr_plugin_abi_version() { return MXR_ABI_VERSION - 1; }
extern "C" void mxr_plugin_register(mxr::Registry&) {
  throw mxr::Error("registered although its ABI version does not match");
}
