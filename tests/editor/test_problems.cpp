// The loader's problems as structure (GraphError::problems()), which `graphrun serve`
// puts on nodes and fields: the same problems as the formatted messages, in their order.
#include <doctest/doctest.h>

#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"

namespace {

mxr::GraphError load_error(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    mxr::load_graph_text(text, "g.json", mxr::builtin_registry(), overrides);
  } catch (const mxr::GraphError& e) {
    return e;
  }
  FAIL("the graph loaded");
  return mxr::GraphError({});
}

}  // namespace

TEST_CASE("GraphError::problems: pointer, node, line, col and the message without its location") {
  auto e = load_error(R"({"format": "mxr.graph", "version": 1,
"nodes": [
  {"id": "cam", "type": "source.test_pattern", "params": {"widht": 320, "fps": -3}},
  {"id": "bm", "type": "stereo.block_match", "params": {"num_disparities": 60}}
],
"edges": [{"from": "cam.image", "to": "bm.left"}, {"from": "cam.image", "to": "bm.right"}, {"from": "cam.nope", "to": "bm.left"}]})");
  const auto& m = e.messages();
  const auto& p = e.problems();
  REQUIRE(p.size() == m.size());
  REQUIRE(p.size() == 4);
  CHECK(m[0].rfind("g.json:3:59: /nodes/0/params/widht: node 'cam' (source.test_pattern): unknown param 'widht'", 0) == 0);
  CHECK(p[0].pointer == "/nodes/0/params/widht");
  CHECK(p[0].node == "cam");
  CHECK(p[0].line == 3);
  CHECK(p[0].col == 59);
  CHECK(p[0].message.rfind("unknown param 'widht' for source.test_pattern", 0) == 0);
  CHECK(p[1].pointer == "/nodes/0/params/fps");
  CHECK(p[1].message == "must be in [0, 1000] (got -3)");
  CHECK(p[2].pointer == "/nodes/1/params/num_disparities");
  CHECK(p[2].node == "bm");
  CHECK(p[2].line == 4);
  CHECK(p[2].message == "must be a multiple of 16 (got 60)");
  CHECK(p[3].pointer == "/edges/2/from");
  CHECK(p[3].node == "cam");
  CHECK(p[3].line == 6);
  // Every formatted message ends with the structured one.
  for (std::size_t i = 0; i < p.size(); ++i) {
    CAPTURE(m[i]);
    CHECK(m[i].size() >= p[i].message.size());
    CHECK(m[i].compare(m[i].size() - p[i].message.size(), std::string::npos, p[i].message) == 0);
  }
}

TEST_CASE("GraphError::problems: a syntax error has its line and column, a --set none") {
  auto syntax = load_error("{\"format\": \"mxr.graph\",\n  \"version\": 1,,\n}");
  REQUIRE(syntax.problems().size() == 1);
  CHECK(syntax.problems()[0].pointer.empty());
  CHECK(syntax.problems()[0].line == 2);
  CHECK(syntax.problems()[0].col == 16);

  std::string ok = R"({"format": "mxr.graph", "version": 1, "nodes": [{"id": "src", "type": "source.test_pattern"}]})";
  auto set = load_error(ok, {"src.width=huge"});
  REQUIRE(set.problems().size() == 1);
  CHECK(set.problems()[0].pointer == "/nodes/0/params/width");
  CHECK(set.problems()[0].line == 0);
  CHECK(set.messages()[0].rfind("--set src.width=huge: ", 0) == 0);
}

TEST_CASE("a --set naming no node is an error on its own, not only beside another problem") {
  std::string ok = R"({"format": "mxr.graph", "version": 1, "nodes": [{"id": "src", "type": "source.test_pattern"}]})";
  auto e = load_error(ok, {"ghost.fps=1"});
  REQUIRE(e.messages().size() == 1);
  CHECK(e.messages()[0] == "--set ghost.fps=1: no node 'ghost' in the graph");
  CHECK(e.problems()[0].message == "--set ghost.fps=1: no node 'ghost' in the graph");
}
