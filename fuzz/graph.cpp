// Graph text -> load_graph_text with the built-in registry. Properties: a file that does
// not load says so only in messages that start with a place in it (FILE:LINE:COL: /pointer),
// and a graph that loads loads again, identically, from its own document. Graph files used
// as nodes ("graph:FILE") come from memory only: "part.json" is a small hand-like part,
// "fuzz.json" the input itself (so the input can use itself); nothing is read from disk.
#include "fuzz/fuzz.hpp"
#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"

namespace {

using mxr::Graph;

bool same(const Graph& a, const Graph& b) {
  if (a.name != b.name || a.doc != b.doc || a.document != b.document) return false;
  if (a.partitions.size() != b.partitions.size() || a.nodes.size() != b.nodes.size() ||
      a.edges.size() != b.edges.size())
    return false;
  for (std::size_t i = 0; i < a.partitions.size(); ++i) {
    const auto &p = a.partitions[i], &q = b.partitions[i];
    if (p.name != q.name || p.threads != q.threads || p.main_thread != q.main_thread) return false;
  }
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    const auto &m = a.nodes[i], &n = b.nodes[i];
    if (m.id != n.id || m.type != n.type || m.partition != n.partition || m.on_error != n.on_error ||
        m.pointer != n.pointer || m.params.all() != n.params.all())
      return false;
  }
  for (std::size_t i = 0; i < a.edges.size(); ++i) {
    const auto &e = a.edges[i], &f = b.edges[i];
    if (e.from.node != f.from.node || e.from.port != f.from.port || e.to.node != f.to.node ||
        e.to.port != f.to.port || e.queue.capacity != f.queue.capacity ||
        e.queue.policy != f.queue.policy || e.type != f.type || e.pointer != f.pointer)
      return false;
  }
  return true;
}

const char* kPart = R"({"format": "mxr.graph", "version": 1, "name": "part",
"inputs": {"image": {"to": ["colour.image"]}},
"outputs": {"mask": {"from": "clean.mask"}},
"params": {"h_min": {"to": "colour.h_min"}, "size": {"to": "clean.size"}},
"nodes": [{"id": "colour", "type": "extract.colour"}, {"id": "clean", "type": "morph.open", "params": {"size": 3}}],
"edges": [{"from": "colour.mask", "to": "clean.mask"}]})";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const mxr::Registry& registry = mxr::builtin_registry();
  const mxr::GraphReader read = [text](const std::string& path) -> std::optional<std::string> {
    if (path == "part.json") return std::string(kPart);
    if (path == "fuzz.json") return std::string(text);
    return std::nullopt;
  };
  Graph graph;
  try {
    graph = mxr::load_graph_text(text, "fuzz.json", registry, {}, read);
  } catch (const mxr::GraphError& e) {
    FUZZ_CHECK(!e.messages().empty(), "a GraphError without messages");
    for (const std::string& m : e.messages()) FUZZ_CHECK(mxr::fuzz::located(m, "fuzz.json", text), m);
    return 0;
  }
  const std::string again = graph.document.dump();
  try {
    FUZZ_CHECK(same(graph, mxr::load_graph_text(again, "again.json", registry, {}, read)),
               "the graph loaded from its own document differs");
  } catch (const mxr::GraphError& e) {
    FUZZ_CHECK(false, std::string("the graph's own document does not load: ") + e.what());
  }
  return 0;
}
