// Typed param handles, rules across params, input paths, and logging: the mistakes a node
// author or a graph author makes are caught before any frame runs.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <spdlog/sinks/ostream_sink.h>
#include <sstream>

#include "runtime/graph.hpp"
#include "runtime/log.hpp"
#include "runtime/node_runner.hpp"
#include "tests/runtime/test_nodes.hpp"

using namespace mxr;
namespace fs = std::filesystem;

namespace {

enum class Mode { Fast, Exact };

// A node with one param of each kind, a rule across two of them and an input path.
class Typed : public NodeBase<Typed> {
 public:
  static constexpr In<std::int64_t> kIn{0, "in"};
  static inline const Param<int> kLow{"low"}, kHigh{"high"};
  static inline const Param<double> kGain{"gain"};
  static inline const Param<bool> kOn{"on"};
  static inline const Param<Mode> kMode{"mode", {{"fast", Mode::Fast}, {"exact", Mode::Exact}}};
  static inline const Param<std::vector<double>> kWeights{"weights"};
  static inline const Param<InputPath> kFile{"file"};
  static inline const Param<OutputPath> kPath{"path"};
  static NodeSpec spec() {
    return NodeSpec("test.typed", "one param of each kind")
        .input(kIn, "int", "in")
        .param(kLow, 1, "low end")
        .param(kHigh, 5, "high end")
        .rule(kHigh, "low <= high", [](const Params& p) { return ordered(p, kLow, kHigh); })
        .param(kGain, 0.5, "gain")
        .range(0, 1)
        .param(kOn, true, "on")
        .param(kMode, Mode::Exact, "mode")
        .param(kWeights, {1, 2}, "weights")
        .param(kFile, "", "a file read")
        .param(kPath, "out/x.txt", "a file written");
  }
  void open(const Params& p, OpenContext&) override {
    low_ = p.get(kLow);
    high_ = p.get(kHigh);
    mode_ = p.get(kMode);
    weights_ = p.get(kWeights);
    file_ = p.get(kFile);
    path_ = p.get(kPath);
  }
  void process(Context&) override {}

  int low_ = 0, high_ = 0;
  Mode mode_ = Mode::Fast;
  std::vector<double> weights_;
  std::string file_, path_;
};

// Emits the capture time of each firing, as NodeRunner gives it.
class CaptureOf : public NodeBase<CaptureOf> {
 public:
  static constexpr In<std::int64_t> kA{0, "a"}, kB{1, "b"};
  static constexpr Out<std::int64_t> kCapture{0, "capture"};
  static NodeSpec spec() {
    return NodeSpec("test.capture_of", "emits its firing's capture time")
        .input(kA, "int", "a")
        .latest_input(kB, "int", "b")
        .output(kCapture, "int", "the firing's capture time");
  }
  void process(Context& ctx) override { ctx.emit(kCapture, std::int64_t(ctx.capture())); }
};

// Declares a handle its spec forgets: open() would read a param no graph can give.
class Forgetful : public NodeBase<Forgetful> {
 public:
  static inline const Param<int> kDeclared{"declared"}, kForgotten{"forgotten"};
  static NodeSpec spec() { return NodeSpec("test.forgetful", "forgets a param").param(kDeclared, 1, "declared"); }
  void process(Context&) override {}
};

// Declares a param by name only: the string form is for bindings, not C++ nodes.
class Untyped : public NodeBase<Untyped> {
 public:
  static NodeSpec spec() {
    return NodeSpec("test.untyped", "a param without handle").param("size", ParamKind::Int, 3, "size");
  }
  void process(Context&) override {}
};

// A rule that names a param the spec lacks.
class BadRule : public NodeBase<BadRule> {
 public:
  static inline const Param<int> kA{"a"};
  static NodeSpec spec() {
    NodeSpec s("test.bad_rule", "a rule about nothing");
    s.param(kA, 1, "a");
    s.rules.push_back({"b", "b > a", [](const Params&) { return std::string(); }});
    return s;
  }
  void process(Context&) override {}
};

const Registry& typed_registry() {
  static const Registry r = [] {
    Registry reg;
    reg.add<Typed>();
    reg.add<CaptureOf>();
    return reg;
  }();
  return r;
}

std::string graph_text(const std::string& params) {
  return R"({"format": "mxr.graph", "version": 1,
 "nodes": [
  {"id": "src", "type": "source.counter"},
  {"id": "t", "type": "test.typed", "params": )" +
         params + R"(}],
 "edges": [{"from": "src.value", "to": "t.in"}]})";
}

const Registry& graph_registry() {
  static const Registry r = [] {
    Registry reg = mxr::testing::test_registry();
    reg.add<Typed>();
    return reg;
  }();
  return r;
}

std::vector<std::string> problems(const std::string& text, const std::string& file = "g.json",
                                  const std::vector<std::string>& sets = {}) {
  try {
    load_graph_text(text, file, graph_registry(), sets);
  } catch (const GraphError& e) {
    for (const auto& m : e.messages()) MESSAGE(m);
    return e.messages();
  }
  return {};
}

}  // namespace

TEST_CASE("typed handles read every kind of param, enums as C++ enums") {
  NodeRunner r(typed_registry(), "test.typed", {{"low", 2}, {"mode", "fast"}, {"weights", {0.5, 0.25, 4}}});
  (void)r;
  const NodeSpec& spec = typed_registry().find("test.typed")->spec;
  CHECK(spec.find_param("mode")->kind == ParamKind::Enum);
  CHECK(spec.find_param("mode")->choices == std::vector<std::string>{"fast", "exact"});
  CHECK(spec.find_param("mode")->default_value == "exact");
  CHECK(spec.find_param("file")->kind == ParamKind::InputPath);
  CHECK(spec.find_param("path")->kind == ParamKind::OutputPath);
  Params p(json{{"low", 2}, {"high", 5}, {"mode", "fast"}, {"weights", {0.5, 4}}, {"on", false}});
  CHECK(p.get(Typed::kLow) == 2);
  CHECK(p.get(Typed::kMode) == Mode::Fast);
  CHECK(p.get(Typed::kWeights) == std::vector<double>{0.5, 4});
  CHECK(p.get(Typed::kOn) == false);
  CHECK(spec.describe()["rules"][0]["param"] == "high");
}

TEST_CASE("NodeRunner: a firing's capture time is its oldest input's, as in the scheduler") {
  NodeRunner r(typed_registry(), "test.capture_of", json::object());
  r.push("a", Packet::make<std::int64_t>(0, 1, 5'000));
  r.push("a", Packet::make<std::int64_t>(0, 2, 40'000));
  r.push("b", Packet::make<std::int64_t>(0, 1, 3'000));  // latest: held for seq 2 as well
  r.run();
  REQUIRE(r.outputs("capture").size() == 2);
  CHECK(r.output<std::int64_t>("capture", 0) == 3'000);
  CHECK(r.output<std::int64_t>("capture", 1) == 3'000);
  CHECK(r.outputs("capture")[1].capture() == 3'000);
}

TEST_CASE("the registry refuses a class whose handles and spec differ") {
  Registry reg;
  CHECK_THROWS_WITH_AS(reg.add<Forgetful>(),
                       "node type 'test.forgetful': param handle 'forgotten' is not declared in the spec, so "
                       "reading it would fail at run time",
                       Error);
  CHECK_THROWS_WITH_AS(reg.add<Untyped>(), doctest::Contains("param 'size' has no typed handle"), Error);
  CHECK_THROWS_WITH_AS(reg.add<BadRule>(), doctest::Contains("a rule names param 'b'"), Error);
  CHECK(reg.find("test.forgetful") == nullptr);
}

TEST_CASE("a rule across params is a load error at the param it names, with file:line:col") {
  auto p = problems(graph_text(R"({"low": 7, "high": 3})"));
  REQUIRE(p.size() == 1);
  CHECK(p[0] == "g.json:4:66: /nodes/1/params/high: node 't' (test.typed): must be >= low (got 3, low is 7)");
  // The default of a param the file does not give takes part too, located at the params.
  p = problems(graph_text(R"({"low": 9})"));
  REQUIRE(p.size() == 1);
  CHECK(p[0].find("g.json:4:47: ") == 0);
  CHECK(p[0].find("/nodes/1/params/high: node 't' (test.typed): must be >= low (got 5, low is 9)") != std::string::npos);
  // Rules run only on params that are valid on their own: one message, not two.
  p = problems(graph_text(R"({"low": "x", "high": 3})"));
  REQUIRE(p.size() == 1);
  CHECK(p[0].find("/nodes/1/params/low") != std::string::npos);
  // --set values meet the rules too.
  p = problems(graph_text(R"({"low": 1})"), "g.json", {"t.high=0"});
  REQUIRE(p.size() == 1);
  CHECK(p[0].find("--set t.high=0: /nodes/1/params/high") == 0);
}

TEST_CASE("input paths resolve against the graph file's folder; outputs and --set paths do not") {
  const fs::path dir = fs::path("graphs") / "sub";
  const std::string text = graph_text(R"({"file": "../data/a.png", "path": "out/t.txt"})");
  Graph g = load_graph_text(text, (dir / "g.json").string(), graph_registry());
  CHECK(g.nodes[1].params.raw("file") == "graphs/data/a.png");
  CHECK(g.nodes[1].params.raw("path") == "out/t.txt");
  CHECK(g.nodes[1].params.input_path("m.obj") == "graphs/sub/m.obj");
  // Absolute and empty paths stay as they are.
  g = load_graph_text(graph_text(R"({"file": "/abs/a.png"})"), (dir / "g.json").string(), graph_registry());
  CHECK(g.nodes[1].params.raw("file") == "/abs/a.png");
  // A path typed on the command line is the user's, relative to the working directory.
  g = load_graph_text(graph_text("{}"), (dir / "g.json").string(), graph_registry(), {"t.file=mine.png"});
  CHECK(g.nodes[1].params.raw("file") == "mine.png");
  // A graph file in the working directory changes nothing.
  g = load_graph_text(graph_text(R"({"file": "a.png"})"), "g.json", graph_registry());
  CHECK(g.nodes[1].params.raw("file") == "a.png");
}

TEST_CASE("logging: levels filter, WarnOnce logs once and counts") {
  std::ostringstream out;
  auto log = std::make_shared<spdlog::logger>("node", std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
  log->set_pattern("%l %v");
  log->set_level(spdlog::level::warn);
  log->info("hidden");
  log->warn("shown");
  WarnOnce drops("edge cam.left -> bm.left dropped a packet");
  for (int i = 0; i < 37; ++i) drops(*log, "seq {}", i);
  drops.summary(*log);
  CHECK(drops.count() == 37);
  CHECK(out.str() ==
        "warning shown\n"
        "warning edge cam.left -> bm.left dropped a packet: seq 0 (further ones are counted, not logged)\n"
        "warning edge cam.left -> bm.left dropped a packet: 37 times in all\n");
  WarnOnce once("camera stopped delivering");
  std::ostringstream().swap(out);
  once(*log);
  once.summary(*log);  // one occurrence: no summary
  CHECK(out.str() == "warning camera stopped delivering (further ones are counted, not logged)\n");
}

TEST_CASE("log levels by name, and loggers made before a new level get it") {
  CHECK(parse_log_level("trace") == spdlog::level::trace);
  CHECK(parse_log_level("warn") == spdlog::level::warn);
  CHECK(parse_log_level("warning") == spdlog::level::warn);
  CHECK(parse_log_level("error") == spdlog::level::err);
  CHECK(parse_log_level("off") == spdlog::level::off);
  CHECK_FALSE(parse_log_level("loud"));
  auto before = make_logger("before");
  configure_logging({spdlog::level::debug, ""});
  CHECK(before->level() == spdlog::level::debug);
  CHECK(make_logger("after")->level() == spdlog::level::debug);
  configure_logging({});
  CHECK(before->level() == spdlog::level::info);
  CHECK_THROWS_WITH_AS(configure_logging({spdlog::level::info, "/proc/no/such/dir/log.txt"}),
                       doctest::Contains("cannot open log file '/proc/no/such/dir/log.txt'"), Error);
}
