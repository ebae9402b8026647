// The graph loader: every class of mistake is reported as
//   file:line:col: /json/pointer: node 'id' (type): what, expected vs got
// and every mistake of a file is reported in one go.
#include <doctest/doctest.h>

#include "runtime/graph.hpp"
#include "runtime/json_pos.hpp"
#include "tests/runtime/test_nodes.hpp"

using namespace mxr;
using mxr::testing::test_registry;

namespace {

// The messages the loader gives for `text`; empty when it loads.
std::vector<std::string> problems(const std::string& text, std::vector<std::string> sets = {}) {
  try {
    load_graph_text(text, "g.json", test_registry(), sets);
  } catch (const GraphError& e) {
    for (const auto& m : e.messages()) MESSAGE(m);  // shown when a check below fails
    return e.messages();
  }
  return {};
}

std::string one_problem(const std::string& text) {
  auto p = problems(text);
  REQUIRE(p.size() == 1);
  return p[0];
}

// A valid two-node graph with `extra` spliced into the counter's params.
std::string counter_graph(const std::string& params) {
  return R"({"format": "mxr.graph", "version": 1,
"nodes": [
  {"id": "src", "type": "source.counter", "params": {)" +
         params + R"(}},
  {"id": "out", "type": "sink.null"}
],
"edges": [{"from": "src.value", "to": "out.in"}]
})";
}

}  // namespace

TEST_CASE("a valid graph loads, with defaults filled in") {
  Graph g = load_graph_text(counter_graph(R"("count": 3)"), "g.json", test_registry());
  REQUIRE(g.nodes.size() == 2);
  CHECK(g.nodes[0].params.raw("count").get<int>() == 3);
  CHECK(g.nodes[0].params.raw("fps").get<double>() == 0.0);
  CHECK(g.edges[0].type == "int");
}

TEST_CASE("JSON syntax errors give line, column and the pointer of the value being read") {
  std::string msg = one_problem("{\"format\": \"mxr.graph\",\n  \"nodes\": [,]}");
  CHECK(msg.rfind("g.json:2:13: /nodes/0: parse error", 0) == 0);
}

TEST_CASE("format and version are checked") {
  auto p = problems(R"({"format": "other", "version": 2, "nodes": []})");
  REQUIRE(p.size() == 2);
  CHECK(p[0] == "g.json:1:12: /format: expected \"mxr.graph\", got \"other\"");
  CHECK(p[1] == "g.json:1:32: /version: expected version 1, got 2");
}

TEST_CASE("unknown keys are errors, with a hint") {
  CHECK(one_problem(R"({"format": "mxr.graph", "version": 1, "nodes": [], "edgez": []})") ==
        "g.json:1:52: /edgez: unknown key 'edgez' (did you mean 'edges'?)");
}

TEST_CASE("unknown params, bad values, ranges and enums name node, pointer, expected and got") {
  CHECK(one_problem(counter_graph(R"("cont": 3)")) ==
        "g.json:3:54: /nodes/0/params/cont: node 'src' (source.counter): unknown param 'cont' for source.counter (did you mean 'count'?)");
  CHECK(one_problem(counter_graph(R"("count": "many")")) ==
        "g.json:3:63: /nodes/0/params/count: node 'src' (source.counter): expected an integer, got string \"many\"");
  CHECK(one_problem(counter_graph(R"("count": -5)")) ==
        "g.json:3:63: /nodes/0/params/count: node 'src' (source.counter): must be in [-1, inf] (got -5)");
  CHECK(one_problem(counter_graph(R"("fps": 2.5, "count": 1.5)")) ==
        "g.json:3:75: /nodes/0/params/count: node 'src' (source.counter): expected an integer, got number 1.5");
  std::string pattern = R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "t", "type": "source.test_pattern", "params": {"pattern": "zebra"}}]})";
  CHECK(one_problem(pattern) ==
        "g.json:2:68: /nodes/0/params/pattern: node 't' (source.test_pattern): expected one of [bars, checkerboard, ball, noise], got \"zebra\"");
}

TEST_CASE("missing required params are errors") {
  CHECK(one_problem(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "v", "type": "source.video"}]})") ==
        "g.json:2:3: /nodes/0/params: node 'v' (source.video): missing required param 'path' (input path)");
}

TEST_CASE("duplicate ids, unknown types and unknown partitions") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "a", "type": "source.counter"},
  {"id": "a", "type": "source.countr"},
  {"id": "b", "type": "sink.null", "partition": "gpu"}]})");
  REQUIRE(p.size() == 3);
  CHECK(p[0] == "g.json:3:10: /nodes/1/id: node 'a': duplicate node id (first at g.json:2:10)");
  CHECK(p[1] == "g.json:3:23: /nodes/1/type: node 'a': unknown node type 'source.countr' (did you mean 'source.counter'?)");
  // The node is left out of the graph, so its unconnected input is not reported as well.
  CHECK(p[2] == "g.json:4:49: /nodes/2/partition: node 'b' (sink.null): unknown partition \"gpu\" (expected one of: default)");
}

TEST_CASE("edges: unknown nodes and ports, type mismatches, doubly connected inputs") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "src", "type": "source.counter"},
  {"id": "img", "type": "source.test_pattern"},
  {"id": "rec", "type": "test.record"}],
"edges": [
  {"from": "src.valu", "to": "rec.in"},
  {"from": "nope.value", "to": "rec.in"},
  {"from": "img.image", "to": "rec.in"},
  {"from": "src.value", "to": "rec.in"}]})");
  REQUIRE(p.size() == 4);
  CHECK(p[0] == "g.json:6:12: /edges/0/from: node 'src' (source.counter): has no output 'valu' (did you mean 'value'?)");
  CHECK(p[1] == "g.json:7:12: /edges/1/from: unknown node 'nope' (expected one of: src, img, rec)");
  CHECK(p[2] == "g.json:8:3: /edges/2: node 'rec' (test.record): type mismatch: img.image gives 'image.bgr8', rec.in expects 'int'");
  CHECK(p[3] == "g.json:9:31: /edges/3/to: node 'rec' (test.record): input rec.in is already connected (by g.json:8:3); an input takes one edge");
}

TEST_CASE("an input connected twice is an error") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "a", "type": "source.counter"},
  {"id": "rec", "type": "test.record"}],
"edges": [
  {"from": "a.value", "to": "rec.in"},
  {"from": "a.value", "to": "rec.in"}]})");
  REQUIRE(p.size() == 1);
  CHECK(p[0] == "g.json:6:29: /edges/1/to: node 'rec' (test.record): input rec.in is already connected (by g.json:5:3); an input takes one edge");
}

TEST_CASE("any ports take the type of what feeds them") {
  CHECK(one_problem(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "img", "type": "source.test_pattern"},
  {"id": "p", "type": "util.passthrough"},
  {"id": "rec", "type": "test.record"}],
"edges": [{"from": "img.image", "to": "p.in"}, {"from": "p.out", "to": "rec.in"}]})") ==
        "g.json:5:48: /edges/1: node 'rec' (test.record): type mismatch: p.out gives 'image.bgr8', rec.in expects 'int'");
}

TEST_CASE("cycles need a util.delay") {
  std::string cycle = R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "a", "type": "util.passthrough"},
  {"id": "b", "type": "util.passthrough"}],
"edges": [{"from": "a.out", "to": "b.in"}, {"from": "b.out", "to": "a.in"}]})";
  CHECK(one_problem(cycle) == "g.json:2:3: /nodes/0: node 'a' (util.passthrough): cycle a -> b -> a has no util.delay in it");
  std::string delayed = R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "a", "type": "util.passthrough"},
  {"id": "b", "type": "util.delay"}],
"edges": [{"from": "a.out", "to": "b.in"}, {"from": "b.out", "to": "a.in"}]})";
  CHECK(problems(delayed).empty());
}

TEST_CASE("partitions: at most one main thread, and queues: policy and capacity") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1,
"partitions": {"m1": {"main_thread": true}, "m2": {"main_thread": true}, "pool": {"threads": 0}},
"nodes": [{"id": "a", "type": "source.counter"}, {"id": "b", "type": "sink.null"}],
"edges": [{"from": "a.value", "to": "b.in", "queue": {"policy": "lifo", "capacity": 0}}]})");
  REQUIRE(p.size() == 4);
  CHECK(p[0] == "g.json:2:67: /partitions/m2/main_thread: at most one main-thread partition (already: 'm1')");
  CHECK(p[1] == "g.json:2:94: /partitions/pool/threads: expected an integer in [1, 1024], got 0");
  CHECK(p[2] == "g.json:4:65: /edges/0/queue/policy: expected one of [block, drop_oldest, latest], got \"lifo\"");
  CHECK(p[3] == "g.json:4:85: /edges/0/queue/capacity: expected an integer in [1, 65536], got 0");
}

TEST_CASE("five mistakes in one file: all five reported, in file order") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1,
"nodes": [
  {"id": "src", "type": "source.test_pattern", "params": {"widht": 320}},
  {"id": "bad", "type": "source.nothing"},
  {"id": "rec", "type": "test.record", "params": {"x": 1}},
  {"id": "src", "type": "sink.null"}
],
"edges": [{"from": "src.image", "to": "rec.in"}]})");
  REQUIRE(p.size() == 5);
  CHECK(p[0] == "g.json:3:59: /nodes/0/params/widht: node 'src' (source.test_pattern): unknown param 'widht' for source.test_pattern (did you mean 'width'?)");
  CHECK(p[1].rfind("g.json:4:25: /nodes/1/type: node 'bad': unknown node type 'source.nothing' (expected one of: sink.image, ", 0) == 0);
  CHECK(p[2] == "g.json:5:51: /nodes/2/params/x: node 'rec' (test.record): unknown param 'x' for test.record");
  CHECK(p[3] == "g.json:6:10: /nodes/3/id: node 'src' (sink.null): duplicate node id (first at g.json:3:10)");
  CHECK(p[4] == "g.json:8:11: /edges/0: node 'rec' (test.record): type mismatch: src.image gives 'image.bgr8', rec.in expects 'int'");
}

TEST_CASE("--set overrides go through the same checks and say where they came from") {
  Graph g = load_graph_text(counter_graph(R"("count": 3)"), "g.json", test_registry(), {"src.count=7", "src.fps=2.5"});
  CHECK(g.nodes[0].params.raw("count").get<int>() == 7);
  CHECK(g.nodes[0].params.raw("fps").get<double>() == 2.5);
  auto p = problems(counter_graph(""), {"src.count=lots", "ghost.fps=1", "nodot"});
  REQUIRE(p.size() == 3);
  CHECK(p[0] == "--set ghost.fps=1: no node 'ghost' in the graph");
  CHECK(p[1] == "--set nodot: expected ID.PARAM=VALUE");
  CHECK(p[2] == "--set src.count=lots: /nodes/0/params/count: node 'src' (source.counter): expected an integer, got string \"lots\"");
}

TEST_CASE("outputs typed by a param: source.images format") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "gt", "type": "source.images", "params": {"pattern": "x/*.png", "format": "disparity"}},
  {"id": "m", "type": "test.mat_record"}],
"edges": [{"from": "gt.image", "to": "m.image"}]})");
  REQUIRE(p.size() == 1);
  CHECK(p[0] == "g.json:4:11: /edges/0: node 'm' (test.mat_record): type mismatch: gt.image gives 'disparity', m.image expects 'image.bgr8'");
}

TEST_CASE("a missing graph file is an error naming it") {
  CHECK_THROWS_WITH_AS(load_graph_file("no/such.json", test_registry()), "no/such.json: cannot open graph file", GraphError);
}

// Files that crashed or fooled the loader (issue 11, found by mutating graphs/*.json): each
// is now an error with a place, never a crash or a library's own message.

TEST_CASE("an edge to a non-string with no nodes at all is two errors, not a crash") {
  // The loader used to look the node up with operator[], which inserted "nodes" into the
  // document and moved the edges under it (ordered_json keeps members in a vector).
  auto p = problems(R"({"format": "mxr.graph", "version": 1,
"edges": [{"from": "src.value", "to": true}]})");
  REQUIRE(p.size() == 3);
  CHECK(p[0] == "g.json:1:1: /: missing key 'nodes'");
  CHECK(p[1] == "g.json:2:20: /edges/0/from: unknown node 'src'");
  CHECK(p[2] == "g.json:2:39: /edges/0/to: expected \"node.port\", got a boolean");
}

TEST_CASE("a number beyond double range is an error at the number") {
  CHECK(one_problem("{\"format\": \"mxr.graph\",\n  \"version\": 628.11e30858}") ==
        "g.json:2:14: /version: number out of range: 628.11e30858 (beyond double range)");
  std::string digits(400, '9');
  CHECK(one_problem("[1, " + digits + "]") ==
        "g.json:1:5: /1: number out of range: " + digits.substr(0, 40) + "... (beyond double range)");
}

TEST_CASE("nesting deeper than kMaxJsonDepth is an error where it gets too deep") {
  // nlohmann parses any depth, but copying, comparing and printing the value recurse.
  const int deep = 100000;
  std::string text = R"({"format": "mxr.graph", "version": 1, "nodes": [], "ui": )" +
                     std::string(deep, '[') + std::string(deep, ']') + "}";
  std::string pointer = "/ui";
  for (int i = 2; i < kMaxJsonDepth + 1; ++i) pointer += "/0";
  CHECK(one_problem(text) == "g.json:1:" + std::to_string(57 + kMaxJsonDepth) + ": " + pointer +
                                 ": nested deeper than 100 levels");
  std::string ok = R"({"format": "mxr.graph", "version": 1, "nodes": [], "ui": )" +
                   std::string(kMaxJsonDepth - 1, '[') + std::string(kMaxJsonDepth - 1, ']') + "}";
  CHECK(problems(ok).empty());
}

TEST_CASE("a key written twice is an error at the second") {
  auto p = problems(R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "src", "type": "source.counter", "params": {"count": 3, "count": 4}},
  {"id": "out", "type": "sink.null"}],
"edges": [{"from": "src.value", "to": "out.in", "to": "out.in"}]})");
  REQUIRE(p.size() == 2);
  CHECK(p[0] == "g.json:2:66: /nodes/0/params/count: key written twice (first at 2:54); JSON keeps only the last");
  CHECK(p[1] == "g.json:4:49: /edges/0/to: key written twice (first at 4:33); JSON keeps only the last");
}

TEST_CASE("escaped keys name the members they are") {
  // "co\u0075nt" is "count": a duplicate, and located although written with an escape.
  auto p = problems(counter_graph(R"("count": 3, "co\u0075nt": 4, "f\u00e9": 1)"));
  REQUIRE(p.size() == 2);
  CHECK(p[0] == "g.json:3:66: /nodes/0/params/count: key written twice (first at 3:54); JSON keeps only the last");
  CHECK(p[1].rfind("g.json:3:83: /nodes/0/params/f\u00e9: node 'src' (source.counter): unknown param 'f\u00e9'", 0) == 0);
}

TEST_CASE("integers a graph gives the runtime are bounded, never wrapped") {
  // 4294967297 used to become 1 thread (get<int> wraps); capacities are allocated up front.
  auto p = problems(R"({"format": "mxr.graph", "version": 1,
"partitions": {"a": {"threads": 4294967297}, "b": {"threads": 18446744073709551615}},
"nodes": [{"id": "x", "type": "source.counter", "partition": "a"}, {"id": "y", "type": "sink.null", "partition": "b"}],
"edges": [{"from": "x.value", "to": "y.in", "queue": {"capacity": 2147483647}}]})");
  REQUIRE(p.size() == 3);
  CHECK(p[0] == "g.json:2:33: /partitions/a/threads: expected an integer in [1, 1024], got 4294967297");
  CHECK(p[1] == "g.json:2:63: /partitions/b/threads: expected an integer in [1, 1024], got 18446744073709551615");
  CHECK(p[2] == "g.json:4:67: /edges/0/queue/capacity: expected an integer in [1, 65536], got 2147483647");
  // Int params are read through a double: beyond 2^53 they are not exact.
  CHECK(one_problem(counter_graph(R"("count": 1e300)")) ==
        "g.json:3:63: /nodes/0/params/count: node 'src' (source.counter): expected an integer in [-2^53, 2^53], got number 1e+300");
  CHECK(one_problem(counter_graph(R"("count": 18446744073709551615)")) ==
        "g.json:3:63: /nodes/0/params/count: node 'src' (source.counter): expected an integer in [-2^53, 2^53], got integer 18446744073709551615");
  CHECK(problems(counter_graph(R"("count": 9007199254740992)")).empty());
}

TEST_CASE("--set values that are not UTF-8 or nest too deep") {
  auto p = problems(counter_graph(""), {"src.count=\xff", "src.fps=" + std::string(1000, '[')});
  REQUIRE(p.size() == 2);
  CHECK(p[0] == "--set \"src.count=\xef\xbf\xbd\": not valid UTF-8");  // U+FFFD for the bad byte
  // Not JSON, so a string: the param check says what it got, in a few bytes.
  CHECK(p[1] == "--set src.fps=" + std::string(1000, '[') +
                    ": /nodes/0/params/fps: node 'src' (source.counter): expected a number, got string \"" +
                    std::string(79, '[') + "...");
}

TEST_CASE("a chain of many nodes is checked without deep recursion") {
  std::string nodes = R"({"id": "n0", "type": "source.counter"})", edges;
  const int n = 20000;
  for (int i = 1; i < n; ++i) {
    nodes += R"(, {"id": "n)" + std::to_string(i) + R"(", "type": "util.passthrough"})";
    edges += std::string(i > 1 ? ", " : "") + R"({"from": "n)" + std::to_string(i - 1) + R"(.)" +
             (i == 1 ? "value" : "out") + R"(", "to": "n)" + std::to_string(i) + R"(.in"})";
  }
  Graph g = load_graph_text(R"({"format": "mxr.graph", "version": 1, "nodes": [)" + nodes +
                                R"(], "edges": [)" + edges + "]}",
                            "g.json", test_registry());
  CHECK(g.nodes.size() == n);
  CHECK(g.edges.size() == n - 1);
}
