// graphrun serve: the browser editor (web/) and its JSON API, on one graph file and the
// folder it lives in. See serve.cpp for the API.
#pragma once

#include <atomic>
#include <string>

#include "runtime/registry.hpp"

namespace mxr::serve {

inline constexpr int kDefaultPort = 8420;

struct Options {
  std::string graph;               // the file to open; "" starts a new graph in the current folder
  std::string host = "127.0.0.1";  // loopback unless asked
  int port = kDefaultPort;         // 0: any free port (printed)
  std::string web_dir;             // the built front end (web/dist)
};

// Serves until `interrupts` (counted by the SIGINT handler) goes up. Returns the exit
// code: 0, or 2 when the graph or the address cannot be used.
int serve(const Options& options, const Registry& registry, const std::atomic<int>& interrupts);

}  // namespace mxr::serve
