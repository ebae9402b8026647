// --set values: each line of the input is one ID.PARAM=VALUE override, applied to the
// shipped graphs/hand_ar.json and graphs/ar_demo.json. Properties: every message names the
// --set it is about or a place in the file, and where the graph loads, each param set holds
// exactly the value given (JSON when it parses, else the string).
#include <fstream>
#include <sstream>
#include <vector>

#include "fuzz/fuzz.hpp"
#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"
#include "runtime/json_pos.hpp"

namespace {

struct Shipped {
  std::string name, text;
};

const std::vector<Shipped>& shipped() {
  static const std::vector<Shipped> graphs = [] {
    std::vector<Shipped> out;
    for (const char* name : {"graphs/hand_ar.json", "graphs/ar_demo.json"}) {
      std::ifstream in(mxr::fuzz::source_path(name));
      std::ostringstream s;
      s << in.rdbuf();
      FUZZ_CHECK(in.good() && !s.str().empty(), std::string("cannot read ") + name);
      out.push_back({name, s.str()});
    }
    return out;
  }();
  return graphs;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> sets;
  std::istringstream lines(std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; std::getline(lines, line);) sets.push_back(line);
  for (const Shipped& g : shipped()) {
    mxr::Graph graph;
    try {
      graph = mxr::load_graph_text(g.text, g.name, mxr::builtin_registry(), sets);
    } catch (const mxr::GraphError& e) {
      for (const std::string& m : e.messages()) {
        bool named = false;
        for (const std::string& s : sets)
          named = named || m.rfind("--set " + s + ": ", 0) == 0 ||
                  m.rfind("--set " + mxr::show_json(mxr::json(s)) + ": ", 0) == 0;
        FUZZ_CHECK(named || mxr::fuzz::located(m, g.name, g.text), m);
      }
      continue;
    }
    // Later overrides of the same param win, as on the command line.
    for (const std::string& s : sets) {
      const auto dot = s.find('.'), eq = s.find('=');
      const std::string id = s.substr(0, dot), param = s.substr(dot + 1, eq - dot - 1);
      std::string value;
      for (const std::string& t : sets)
        if (t.compare(0, eq + 1, s, 0, eq + 1) == 0) value = t.substr(eq + 1);
      mxr::JsonSyntaxError not_json;
      const mxr::json expected = mxr::parse_json(value, not_json).value_or(mxr::json(value));
      const int n = graph.find_node(id);
      FUZZ_CHECK(n >= 0, "--set " + s + " loaded, but there is no node '" + id + "'");
      const mxr::json& params = graph.nodes[n].params.all();
      FUZZ_CHECK(params.contains(param) && params[param] == expected,
                 "--set " + s + " loaded, but the param holds " +
                     (params.contains(param) ? mxr::show_json(params[param]) : std::string("nothing")));
    }
  }
  return 0;
}
