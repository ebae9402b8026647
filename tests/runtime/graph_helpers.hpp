#pragma once

#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"
#include "tests/runtime/test_nodes.hpp"

namespace mxr::testing {

// A graph document from nodes and edges, in one pool of `threads`.
inline json graph_doc(json nodes, json edges, int threads = 2) {
  for (auto& n : nodes)
    if (!n.contains("partition")) n["partition"] = "pool";
  return {{"format", "mxr.graph"},
          {"version", 1},
          {"partitions", {{"pool", {{"threads", threads}}}}},
          {"nodes", nodes},
          {"edges", edges}};
}

inline Graph load(const json& doc) { return load_graph_text(doc.dump(2), "test.json", test_registry()); }

inline RunStats run_doc(const json& doc, RunOptions options = {}) {
  Recorder::get().clear();
  Graph g = load(doc);
  Scheduler s(g, options);
  s.open();
  s.run();
  return s.stats();
}

inline const NodeStats& node_stats(const RunStats& r, const std::string& id) {
  for (const auto& n : r.nodes)
    if (n.id == id) return n;
  throw Error("no node " + id);
}

}  // namespace mxr::testing
