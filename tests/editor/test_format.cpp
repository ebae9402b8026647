// The canonical layout of graph files (runtime/graph_format.hpp): numbers as JavaScript
// writes them, one line when it fits, nothing reordered, and every shipped graph in it.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "runtime/graph.hpp"
#include "runtime/graph_format.hpp"

namespace fs = std::filesystem;
using mxr::json;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string number(const char* text) { return mxr::format_number(json::parse(text)); }

// A random document of nested objects, arrays, strings and numbers.
json random_value(std::mt19937& rng, int depth) {
  std::uniform_int_distribution<int> kind(0, depth > 3 ? 3 : 5), len(0, 6);
  switch (kind(rng)) {
    case 0: return std::uniform_int_distribution<int>(-1000, 1000)(rng);
    case 1: return std::uniform_real_distribution<double>(-1e3, 1e3)(rng);
    case 2: return std::string(static_cast<std::size_t>(len(rng)) * 7, 'a' + static_cast<char>(len(rng)));
    case 3: return json(len(rng) % 2 == 0);
    case 4: {
      json a = json::array();
      for (int i = len(rng); i > 0; --i) a.push_back(random_value(rng, depth + 1));
      return a;
    }
    default: {
      json o = json::object();
      for (int i = len(rng); i > 0; --i) o["k" + std::to_string(i) + std::string(static_cast<std::size_t>(len(rng)), 'x')] = random_value(rng, depth + 1);
      return o;
    }
  }
}

}  // namespace

TEST_CASE("format_number: numbers are spelled as JavaScript's JSON.stringify spells them") {
  // Each expected value is what node's JSON.stringify(JSON.parse(text)) prints.
  CHECK(number("1.0") == "1");
  CHECK(number("0.40") == "0.4");
  CHECK(number("-0.0") == "0");
  CHECK(number("1e21") == "1e+21");
  CHECK(number("1e20") == "100000000000000000000");
  CHECK(number("1e-7") == "1e-7");
  CHECK(number("0.000001") == "0.000001");
  CHECK(number("1.5e-7") == "1.5e-7");
  CHECK(number("-2.5e-10") == "-2.5e-10");
  CHECK(number("5e-324") == "5e-324");
  CHECK(number("1.7976931348623157e308") == "1.7976931348623157e+308");
  CHECK(number("123456789012345680000.0") == "123456789012345680000");
  CHECK(number("12345678.9") == "12345678.9");
  CHECK(number("0.30000000000000004") == "0.30000000000000004");
  CHECK(number("319.5") == "319.5");
  CHECK(number("-7") == "-7");
  CHECK(number("640") == "640");
}

TEST_CASE("format_graph: one line when it fits in 100 columns, else one member per line") {
  CHECK(mxr::format_graph(json::parse(R"({"a":1,"b":[1,2.50],"c":{}, "d": []})")) ==
        "{\"a\": 1, \"b\": [1, 2.5], \"c\": {}, \"d\": []}\n");

  // {"k": "..."} holds 9 + n columns: n = 91 fills the line, one more breaks it.
  std::string s91(91, 'x');
  CHECK(mxr::format_graph(json{{"k", s91}}) == "{\"k\": \"" + s91 + "\"}\n");
  CHECK(mxr::format_graph(json{{"k", s91 + "x"}}) == "{\n  \"k\": \"" + s91 + "x\"\n}\n");

  // The comma after a member counts: `  "a": ["..."]` is 100 columns, 101 with a comma.
  std::string s89(89, 'y');
  json last = {{"b", 1}, {"a", {s89}}};
  CHECK(mxr::format_graph(last) == "{\n  \"b\": 1,\n  \"a\": [\"" + s89 + "\"]\n}\n");
  json first = {{"a", {s89}}, {"b", 1}};
  CHECK(mxr::format_graph(first) == "{\n  \"a\": [\n    \"" + s89 + "\"\n  ],\n  \"b\": 1\n}\n");
}

TEST_CASE("format_graph: keeps the order of keys, strings escaped as JSON.stringify does") {
  json doc = json::parse(R"({"z": 1, "a": "tab\tquote\" slash/ \u0001 é", "m": null})");
  CHECK(mxr::format_graph(doc) == "{\"z\": 1, \"a\": \"tab\\tquote\\\" slash/ \\u0001 é\", \"m\": null}\n");
}

TEST_CASE("format_graph: formatting is idempotent and keeps the value, on random documents") {
  std::mt19937 rng(7);
  for (int i = 0; i < 300; ++i) {
    json doc = json::object();
    doc["nodes"] = random_value(rng, 0);
    doc["ui"] = random_value(rng, 1);
    std::string once = mxr::format_graph(doc);
    json back = json::parse(once);
    CAPTURE(once);
    // Same structure, key order and values (nlohmann compares 3 and 3.0 as equal numbers).
    CHECK(back == doc);
    CHECK(mxr::format_graph(back) == once);
  }
}

TEST_CASE("format_graph_text: a text that is not JSON is an error with file:line:col") {
  try {
    mxr::format_graph_text("{\"nodes\": [\n  1,\n  ]\n}", "g.json");
    FAIL("no error");
  } catch (const mxr::GraphError& e) {
    REQUIRE(e.messages().size() == 1);
    CHECK(e.messages()[0].rfind("g.json:3:3: /nodes/1: parse error", 0) == 0);
    REQUIRE(e.problems().size() == 1);
    CHECK(e.problems()[0].line == 3);
    CHECK(e.problems()[0].col == 3);
  }
}

TEST_CASE("graphs/: every shipped graph is in the canonical layout (graphrun fmt writes it)") {
  int count = 0;
  for (const auto& e : fs::recursive_directory_iterator("graphs")) {
    if (e.path().extension() != ".json") continue;
    CAPTURE(e.path().string());
    std::string text = read(e.path());
    CHECK_MESSAGE(mxr::format_graph_text(text, e.path().string()) == text,
                  "run: build/bin/graphrun fmt " << e.path().string());
    ++count;
  }
  CHECK(count >= 4);
}

namespace {

struct Run {
  int code = -1;
  std::string err;
};

// graphrun with `args` (already shell-quoted where needed), stderr captured.
Run graphrun(const std::string& args, const fs::path& scratch) {
  fs::path err = scratch / "stderr";
  int status = std::system((std::string(GRAPHRUN) + " " + args + " 2>" + err.string()).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read(err)};
}

}  // namespace

TEST_CASE("graphrun fmt: rewrites in place, --check names what is not canonical (exit 1), bad JSON exit 2" * doctest::timeout(60)) {
  fs::path dir = fs::temp_directory_path() / ("mxr_test_fmt_" + std::to_string(getpid()));
  fs::create_directories(dir);
  fs::path f = dir / "g.json", good = dir / "good.json", bad = dir / "bad.json";
  std::ofstream(f) << R"({"format":"mxr.graph","version":1.0,"nodes":[]})";
  std::ofstream(good) << "{\"format\": \"mxr.graph\", \"version\": 1, \"nodes\": []}\n";
  std::ofstream(bad) << "{\"format\": \n";

  Run check = graphrun("fmt --check " + f.string() + " " + good.string(), dir);
  CHECK(check.code == 1);
  CHECK(check.err == f.string() + ": not in the canonical layout (graphrun fmt " + f.string() + " rewrites it)\n");
  CHECK(read(f) == R"({"format":"mxr.graph","version":1.0,"nodes":[]})");

  Run rewrite = graphrun("fmt " + f.string() + " " + good.string(), dir);
  CHECK(rewrite.code == 0);
  CHECK(rewrite.err == f.string() + ": formatted\n");
  CHECK(read(f) == read(good));
  CHECK(graphrun("fmt --check " + f.string(), dir).code == 0);

  Run broken = graphrun("fmt " + bad.string(), dir);
  CHECK(broken.code == 2);
  CHECK(broken.err.rfind(bad.string() + ":2:1: /format: parse error", 0) == 0);
  CHECK(read(bad) == "{\"format\": \n");

  Run piped = graphrun("fmt - < " + f.string() + " > " + (dir / "out.json").string(), dir);
  CHECK(piped.code == 0);
  CHECK(read(dir / "out.json") == read(good));
  fs::remove_all(dir);
}
