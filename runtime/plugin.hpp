// Plugins: node types (and port types) from a shared library built outside this
// repository against an installed mxr; graphrun loads them from MXR_PLUGIN_PATH and
// --plugin FILE (the GStreamer habit: GST_PLUGIN_PATH, GST_PLUGIN_DEFINE).
//
//   // skin.cpp, built into libmxr_skin.so (examples/plugin/)
//   #include "runtime/plugin.hpp"
//   MXR_PLUGIN(registry) { registry.add<mxr_skin::SkinClassifier>(); }
//
// MXR_PLUGIN defines the two C functions a plugin exports: mxr_plugin_abi_version(), the
// MXR_ABI_VERSION of the headers it was compiled with, and mxr_plugin_register(Registry&).
// The loader checks the version before it registers anything. A plugin links
// libmxr_runtime.so (and libmxr_nodes.so for the vision types), so it and graphrun share one
// runtime: one registry, one set of port types. A loaded plugin is never unloaded: the
// code of its node types lives in it.
#pragma once

#include <string>
#include <vector>

#include "runtime/registry.hpp"

// Bump when a public header changes in a way a built plugin would notice (a class layout,
// a virtual function, a signature). It is also the shared libraries' SOVERSION.
#define MXR_ABI_VERSION 2

#define MXR_PLUGIN(registry)                                                                 \
  extern "C" __attribute__((visibility("default"))) int mxr_plugin_abi_version() {           \
    return MXR_ABI_VERSION;                                                                  \
  }                                                                                          \
  extern "C" __attribute__((visibility("default"))) void mxr_plugin_register(                \
      ::mxr::Registry& registry)

namespace mxr {

// The MXR_ABI_VERSION this libmxr_runtime was built with.
int abi_version();

// Loads one plugin file and registers its types, tagged with `file` as their origin.
// Throws mxr::Error starting "FILE: " when it cannot be loaded (with dlerror's reason), is no
// mxr plugin, was built against another ABI version (naming both), or its registration
// fails (a type registered twice names both origins). The registry may then hold some of
// its types: the caller is expected to stop.
void load_plugin(Registry& registry, const std::string& file);

// The plugin files a search path (MXR_PLUGIN_PATH) names: colon-separated entries, each a file or a folder
// (the *.so files in it, sorted); empty entries are skipped. Throws mxr::Error for an
// entry that does not exist.
std::vector<std::string> plugin_search_path(const std::string& path);

// Loads each file in order, a file named twice (by its real path) once. Every failure is
// reported in one mxr::Error, one line per file.
void load_plugins(Registry& registry, const std::vector<std::string>& files);

}  // namespace mxr
