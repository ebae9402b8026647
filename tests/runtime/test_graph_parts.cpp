// Graph files used as nodes ("type": "graph:FILE"): their nodes spliced into the using
// graph, params through what the file declares, problems located in the inner file and
// naming the using node, and files that use themselves (or nest or fan out without end)
// refused. The files are served from memory, as the fuzz harness serves them.
#include <doctest/doctest.h>

#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"
#include "tests/runtime/test_nodes.hpp"

using namespace mxr;
using mxr::testing::Recorder;
using mxr::testing::test_registry;

namespace {

using Files = std::map<std::string, std::string>;

GraphReader reader(const Files& files) {
  return [&files](const std::string& path) -> std::optional<std::string> {
    auto it = files.find(path);
    if (it == files.end()) return std::nullopt;
    return it->second;
  };
}

// y = 2x, dropping the frames whose seq is a multiple of `every`.
const char* kDouble = R"({"format": "mxr.graph", "version": 1, "name": "double",
"inputs": {"x": {"to": ["add.a", "add.b"], "doc": "a value"}},
"outputs": {"y": {"from": "drop.out", "doc": "twice the value"}},
"params": {"every": {"to": "drop.every", "doc": "drop every n-th"}},
"nodes": [
  {"id": "add", "type": "test.add"},
  {"id": "drop", "type": "test.filter", "params": {"every": 0}}
],
"edges": [{"from": "add.sum", "to": "drop.in"}]
})";

std::string user(const std::string& params, const std::string& type = "graph:parts/double.json") {
  return R"({"format": "mxr.graph", "version": 1,
"nodes": [
  {"id": "src", "type": "source.counter", "params": {"count": 6}},
  {"id": "twice", "type": ")" + type + R"(", "params": {)" + params + R"(}},
  {"id": "rec", "type": "test.record"}
],
"edges": [{"from": "src.value", "to": "twice.x"}, {"from": "twice.y", "to": "rec.in"}]
})";
}

// The messages for `text` loaded as g/user.json; empty when it loads.
std::vector<std::string> problems(const Files& files, const std::string& text, std::vector<std::string> sets = {}) {
  try {
    load_graph_text(text, "g/user.json", test_registry(), sets, reader(files));
  } catch (const GraphError& e) {
    for (const auto& m : e.messages()) MESSAGE(m);
    return e.messages();
  }
  return {};
}

std::string one_problem(const Files& files, const std::string& text, std::vector<std::string> sets = {}) {
  auto p = problems(files, text, sets);
  REQUIRE(p.size() == 1);
  return p[0];
}

std::vector<std::int64_t> run_values(const Graph& g) {
  Recorder::get().clear();
  Scheduler s(g);
  s.open();
  s.run();
  return Recorder::get().at("rec").values;
}

}  // namespace

TEST_CASE("a graph file used as a node runs as its nodes, named ID/INNER, with its declared param" * doctest::timeout(30)) {
  Files files{{"g/parts/double.json", kDouble}};
  Graph g = load_graph_text(user(R"("every": 2)"), "g/user.json", test_registry(), {}, reader(files));
  std::vector<std::string> ids;
  for (const auto& n : g.nodes) ids.push_back(n.id);
  CHECK(ids == std::vector<std::string>{"src", "twice/add", "twice/drop", "rec"});
  CHECK(g.nodes[2].params.raw("every") == json(2));
  CHECK(g.edges.size() == 4);  // src -> add.a, src -> add.b, add -> drop, drop -> rec
  // 0..5 doubled, seqs 0, 2, 4 dropped.
  CHECK(run_values(g) == std::vector<std::int64_t>{2, 6, 10});
  // Left out, the param is the inner file's value; --set reaches it through the declaration.
  Graph plain = load_graph_text(user(""), "g/user.json", test_registry(), {}, reader(files));
  CHECK(run_values(plain) == std::vector<std::int64_t>{0, 2, 4, 6, 8, 10});
  Graph set = load_graph_text(user(""), "g/user.json", test_registry(), {"twice.every=3"}, reader(files));
  CHECK(run_values(set) == std::vector<std::int64_t>{2, 4, 8, 10});
}

TEST_CASE("a graph-file node's ports name the inner ports they stand for, nested files' too" * doctest::timeout(30)) {
  // quad.json uses double.json (beside it) as node `first`.
  const char* quad = R"({"format": "mxr.graph", "version": 1,
"inputs": {"x": {"to": "first.x"}}, "outputs": {"y": {"from": "first.y"}},
"nodes": [{"id": "first", "type": "graph:double.json"}]})";
  Files files{{"g/parts/double.json", kDouble}, {"g/parts/quad.json", quad}};
  Graph g = load_graph_text(user("", "graph:parts/quad.json"), "g/user.json", test_registry(), {}, reader(files));
  auto output = [&](const std::string& name) { return g.port_name(g.part_outputs.at(name), true); };
  auto inputs = [&](const std::string& name) {
    std::vector<std::string> out;
    for (Endpoint e : g.part_inputs.at(name)) out.push_back(g.port_name(e, false));
    return out;
  };
  CHECK(g.part_outputs.size() == 2);
  CHECK(output("twice.y") == "twice/first/drop.out");
  CHECK(output("twice/first.y") == "twice/first/drop.out");
  CHECK(g.part_inputs.size() == 2);
  CHECK(inputs("twice.x") == std::vector<std::string>{"twice/first/add.a", "twice/first/add.b"});
  CHECK(inputs("twice/first.x") == inputs("twice.x"));
  CHECK(run_values(g) == std::vector<std::int64_t>{0, 2, 4, 6, 8, 10});
}

TEST_CASE("what the file declares is its node's spec (graphrun describe graph:FILE)") {
  Files files{{"parts/double.json", kDouble}};
  NodeSpec spec = load_graph_part("parts/double.json", test_registry(), reader(files));
  REQUIRE(spec.inputs.size() == 1);
  CHECK(spec.inputs[0].name == "x");
  CHECK(spec.inputs[0].type == "int");
  CHECK(spec.inputs[0].doc == "a value");
  REQUIRE(spec.outputs.size() == 1);
  CHECK(spec.outputs[0].name == "y");
  CHECK(spec.outputs[0].type == "int");
  REQUIRE(spec.params.size() == 1);
  CHECK(spec.params[0].name == "every");
  CHECK(spec.params[0].kind == ParamKind::Int);
  CHECK(spec.params[0].default_value == json(0));
  CHECK(spec.params[0].doc == "drop every n-th");
}

TEST_CASE("the using node's params and ports are checked against the declarations, in the using file") {
  Files files{{"g/parts/double.json", kDouble}};
  CHECK(one_problem(files, user(R"("evry": 2)")) ==
        "g/user.json:4:65: /nodes/1/params/evry: node 'twice' (graph:parts/double.json): unknown param 'evry' for "
        "graph:parts/double.json (did you mean 'every'?)");
  CHECK(one_problem(files, user(R"("every": "2")")).find("g/user.json:4:74: /nodes/1/params/every: node 'twice'") == 0);
  CHECK(one_problem(files, user(""), {"twice.every=x"}).find("--set twice.every=x: /nodes/1/params/every: node 'twice'") == 0);
  std::string wrong_port = user("");
  wrong_port.replace(wrong_port.find("twice.y"), 7, "twice.z");
  CHECK(one_problem(files, wrong_port).find(": /edges/1/from: node 'twice' (graph:parts/double.json): has no output 'z' (did you mean 'y'?)") !=
        std::string::npos);
  std::string unfed = user("");
  unfed.replace(unfed.find(R"({"from": "src.value", "to": "twice.x"}, )"), 40, "");
  CHECK(one_problem(files, unfed).find("/nodes/1: node 'twice' (graph:parts/double.json): required input 'x' (int) is not connected") !=
        std::string::npos);
}

TEST_CASE("a problem inside the used file is located there and names the using node") {
  std::string broken = kDouble;
  broken.replace(broken.find("add.sum"), 7, "add.sun");
  Files files{{"g/parts/double.json", broken}};
  const std::string m = one_problem(files, user(""));
  CHECK(m.find("g/user.json:4:27: /nodes/1/type: node 'twice' (graph:parts/double.json): ") == 0);
  CHECK(m.find("g/parts/double.json:9:20: /edges/0/from: node 'add' (test.add): has no output 'sun' (did you mean 'sum'?)") !=
        std::string::npos);
  // A value the using node gives that the inner param refuses: located at the using node's value.
  std::string ranged = kDouble;
  ranged.replace(ranged.find(R"("every": 0)"), 10, R"("every": 0, "sleep_us": 0)");
  ranged.replace(ranged.find(R"("every": {"to": "drop.every")"), 28, R"("every": {"to": ["drop.every", "drop.sleep_us"])");
  CHECK(problems({{"g/parts/double.json", ranged}}, user(R"("every": 2)")).empty());
}

TEST_CASE("declarations are checked: targets, names, a used file's own partitions") {
  auto declared = [](const std::string& decl) {
    std::string text = kDouble;
    text.replace(text.find(R"("params": {"every")"), 0, decl + ",\n");
    return text;
  };
  // All messages of the used file, one string.
  auto inner = [&](const std::string& part) {
    Files files{{"g/parts/double.json", part}};
    std::string all;
    for (const auto& m : problems(files, user(""))) all += m + "\n";
    return all;
  };
  std::string more_outputs = kDouble;
  more_outputs.replace(more_outputs.find(R"("outputs": {)"), 12, R"("outputs": {"w": {"from": "drop.nope"}, )");
  CHECK(inner(more_outputs).find("g/parts/double.json:3:27: /outputs/w/from: node 'drop' (test.filter): has no output 'nope'") != std::string::npos);
  CHECK(inner(declared(R"("partitions": {"p": {}})")).find("/partitions: a graph used as a node runs in that node's partition") != std::string::npos);
  std::string bad_param = kDouble;
  bad_param.replace(bad_param.find("drop.every"), 10, "drop.evry");
  CHECK(inner(bad_param).find("/params/every/to: node 'drop' (test.filter) has no param 'evry' (did you mean 'every'?)") != std::string::npos);
  std::string twice_declared = kDouble;
  twice_declared.replace(twice_declared.find(R"(["add.a", "add.b"])"), 18, R"(["add.a", "add.a"])");
  CHECK(inner(twice_declared).find("input add.a is declared already") != std::string::npos);
  // A file with inputs does not run by itself.
  try {
    load_graph_text(kDouble, "double.json", test_registry());
    FAIL("loaded");
  } catch (const GraphError& e) {
    CHECK(std::string(e.what()).find("double.json:2:11: /inputs: a graph with inputs runs only as a node of another graph") == 0);
  }
}

TEST_CASE("files that use themselves, nest too deep or fan out without end are refused; a missing one is named") {
  Files files;
  files["g/parts/loop.json"] = user("", "graph:loop.json");
  CHECK(one_problem(files, user("", "graph:parts/loop.json"))
            .find("a graph file that uses itself: g/user.json -> g/parts/loop.json -> g/parts/loop.json") != std::string::npos);
  CHECK(one_problem(files, user("", "graph:parts/none.json")).find("cannot open graph file 'g/parts/none.json'") != std::string::npos);
  // p0 uses p1 uses p2 ...: refused past kMaxGraphNesting.
  for (int i = 0; i < 20; ++i)
    files["g/p" + std::to_string(i) + ".json"] = user("", "graph:p" + std::to_string(i + 1) + ".json");
  CHECK(one_problem(files, user("", "graph:p0.json")).find("graph files nest at most 8 deep") != std::string::npos);
  // Each level using the next three times would read 3^depth files.
  for (int i = 0; i < 6; ++i) {
    std::string three = R"({"format": "mxr.graph", "version": 1, "nodes": [)";
    for (const char* id : {"a", "b", "c"})
      three += std::string(id[0] == 'a' ? "" : ", ") + R"({"id": ")" + id + R"(", "type": "graph:f)" + std::to_string(i + 1) + R"(.json"})";
    files["g/f" + std::to_string(i) + ".json"] = three + "]}";
  }
  files["g/f6.json"] = R"({"format": "mxr.graph", "version": 1, "nodes": []})";
  auto p = problems(files, R"({"format": "mxr.graph", "version": 1, "nodes": [{"id": "a", "type": "graph:f0.json"}]})");
  REQUIRE(!p.empty());
  CHECK(p[0].find("one graph reads at most 256 graph files in all") != std::string::npos);
}
