// graphrun: validate, describe and run mxr graph files.
//
//   graphrun run graphs/hand_ar.json --frames 300 --stats
//   graphrun validate graphs/*.json
//   graphrun describe stereo.block_match
//   graphrun fmt graphs/*.json
//   graphrun serve graphs/hand_ar.json      (the browser editor, http://127.0.0.1:8420/)
//   graphrun --plugin build/libmxr_skin.so nodes     (or MXR_PLUGIN_PATH=dir:file.so)
//
// Exit codes: 0 success, 1 runtime failure, 2 invalid graph or usage.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "nodes/opencv_parallel.hpp"
#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"
#include "runtime/graph_format.hpp"
#include "runtime/heap.hpp"
#include "runtime/json_pos.hpp"
#include "runtime/log.hpp"
#include "runtime/plugin.hpp"
#include "runtime/scheduler.hpp"
#include "runtime/schema.hpp"
#include "tools/graphrun/serve.hpp"

namespace {

constexpr int kOk = 0, kRuntimeFailure = 1, kInvalid = 2;

void write_json_file(const std::string& path, const mxr::json& j) {
  std::ofstream out(path);
  out << j.dump(2) << '\n';
  if (!out) throw mxr::Error("cannot write '" + path + "'");
}

// SIGINT stops the sources and lets the graph drain; a second one ends the process. The
// handler only counts (any thread may take the signal); the monitor thread acts on it.
std::atomic<int> g_interrupts{0};

extern "C" void on_interrupt(int) {
  if (g_interrupts.fetch_add(1) >= 1) std::_Exit(130);
}

void install_interrupt_handler() {
  for (int sig : {SIGINT, SIGTERM}) {
    struct sigaction old {};
    sigaction(sig, nullptr, &old);
    if (old.sa_handler == SIG_IGN) continue;  // started with it ignored (nohup, &): keep it so
    struct sigaction sa {};
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(sig, &sa, nullptr);
  }
}

class Monitor {
 public:
  Monitor(mxr::Scheduler& s, bool progress) : scheduler_(s), progress_(progress) {
    thread_ = std::thread([this] { loop(); });
  }
  ~Monitor() {
    done_ = true;
    thread_.join();
    if (drawn_) std::fputs("\n", stderr);
  }

 private:
  void loop() {
    int handled = 0;
    while (!done_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (g_interrupts.load() > handled) {
        handled = g_interrupts.load();
        std::fputs("\ngraphrun: stopping sources, draining (Ctrl-C again to quit now)\n", stderr);
        scheduler_.request_stop();
      }
      if (progress_ && ++ticks_ % 4 == 0) draw();
    }
  }
  void draw() {
    std::int64_t total = scheduler_.progress_total(), done = scheduler_.progress_done();
    if (total <= 0) return;
    int width = 40, filled = static_cast<int>(width * std::min<std::int64_t>(done, total) / total);
    std::fprintf(stderr, "\r[%s%s] %lld/%lld", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), static_cast<long long>(done),
                 static_cast<long long>(total));
    drawn_ = true;
  }

  mxr::Scheduler& scheduler_;
  bool progress_;
  std::atomic<bool> done_{false};
  bool drawn_ = false;
  int ticks_ = 0;
  std::thread thread_;
};

struct RunArgs {
  std::string graph;
  std::vector<std::string> sets;
  std::int64_t frames = -1;
  bool stats = false, quiet = false;
  std::string stats_json, trace, log_level, log_file;
};

// --quiet keeps errors only; --log-level wins over MXR_LOG_LEVEL, which wins over info.
mxr::LogConfig log_config(const RunArgs& a) {
  mxr::LogConfig c;
  c.level = mxr::log_level_from_env().value_or(spdlog::level::info);
  if (a.quiet) c.level = spdlog::level::err;
  if (!a.log_level.empty()) c.level = *mxr::parse_log_level(a.log_level);
  c.file = a.log_file;
  return c;
}

int run(const mxr::Registry& registry, const RunArgs& a) {
  try {
    mxr::configure_logging(log_config(a));
  } catch (const std::exception& e) {
    std::cerr << "graphrun: " << e.what() << '\n';
    return kInvalid;
  }
  mxr::Graph graph;
  try {
    graph = mxr::load_graph_file(a.graph, registry, a.sets);
  } catch (const mxr::GraphError& e) {
    for (const auto& m : e.messages()) std::cerr << m << '\n';
    return kInvalid;
  }
  mxr::Scheduler scheduler(graph, {a.frames, a.trace});
  try {
    scheduler.open();
  } catch (const std::exception& e) {
    std::cerr << a.graph << ": " << e.what() << '\n';
    return kRuntimeFailure;
  }
  int code = kOk;
  {
    Monitor monitor(scheduler, !a.quiet && isatty(STDERR_FILENO));
    const mxr::HeapTrimmer trimmer;
    try {
      scheduler.run();
    } catch (const std::exception& e) {
      std::cerr << a.graph << ": " << e.what() << '\n';
      code = kRuntimeFailure;
    }
  }
  mxr::RunStats stats = scheduler.stats();
  try {
    if (a.stats) std::cout << stats.table();
    if (!a.stats_json.empty()) write_json_file(a.stats_json, stats.to_json());
  } catch (const std::exception& e) {
    std::cerr << "graphrun: " << e.what() << '\n';
    return kRuntimeFailure;
  }
  if (!a.quiet)
    std::fprintf(stderr, "graphrun: %s: %lld frames in %.2f s\n", graph.name.empty() ? a.graph.c_str() : graph.name.c_str(),
                 static_cast<long long>(stats.frames), stats.wall_s);
  return code;
}

int validate(const mxr::Registry& registry, const std::vector<std::string>& files, const std::vector<std::string>& sets) {
  int code = kOk;
  for (const auto& f : files) {
    try {
      // A graph file meant as a node of other graphs is checked as one (its inputs open).
      std::optional<std::string> text = mxr::read_graph_file(f);
      mxr::JsonSyntaxError syntax;  // reported by the loader below
      std::optional<mxr::json> doc = text ? mxr::parse_json(*text, syntax) : std::nullopt;
      if (doc && mxr::is_graph_part(*doc))
        mxr::load_graph_part(f, registry);
      else
        mxr::load_graph_file(f, registry, sets);
      std::cout << f << ": ok\n";
    } catch (const mxr::GraphError& e) {
      for (const auto& m : e.messages()) std::cerr << m << '\n';
      code = kInvalid;
    }
  }
  return code;
}

std::string read_all(std::istream& in) {
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Rewrites each file in the canonical layout (runtime/graph_format.hpp); "-" formats
// stdin to stdout. With `check`, writes nothing and names the files not in it (exit 1).
int format_files(const std::vector<std::string>& files, bool check) {
  int code = kOk;
  for (const auto& f : files) {
    std::string text;
    if (f == "-") {
      text = read_all(std::cin);
    } else {
      std::ifstream in(f, std::ios::binary);
      if (!in) {
        std::cerr << f << ": cannot open graph file\n";
        code = kInvalid;
        continue;
      }
      text = read_all(in);
    }
    std::string canonical;
    try {
      canonical = mxr::format_graph_text(text, f == "-" ? "<stdin>" : f);
    } catch (const mxr::GraphError& e) {
      for (const auto& m : e.messages()) std::cerr << m << '\n';
      code = kInvalid;
      continue;
    }
    if (f == "-" && !check) {
      std::cout << canonical;
    } else if (canonical != text) {
      if (check) {
        std::cerr << f << ": not in the canonical layout (graphrun fmt " << f << " rewrites it)\n";
        if (code == kOk) code = kRuntimeFailure;
      } else {
        std::ofstream out(f, std::ios::binary | std::ios::trunc);
        out << canonical;
        if (!out) throw mxr::Error("cannot write '" + f + "'");
        std::cerr << f << ": formatted\n";
      }
    }
  }
  return code;
}

// The describe object with where the type comes from.
mxr::json describe_with_origin(const mxr::NodeType& t) {
  mxr::json j = t.spec.describe();
  j["origin"] = mxr::describe_origin(t.origin);
  return j;
}

// Grouped by origin: the built-in types, then each plugin's.
int list_nodes(const mxr::Registry& registry, bool as_json) {
  const auto all = registry.all();
  if (as_json) {
    mxr::json j = mxr::json::array();
    for (const auto* t : all) j.push_back(describe_with_origin(*t));
    std::cout << j.dump(2) << '\n';
    return kOk;
  }
  std::vector<std::string> origins;
  for (const auto* t : all)
    if (std::find(origins.begin(), origins.end(), t->origin) == origins.end()) origins.push_back(t->origin);
  std::sort(origins.begin(), origins.end());  // "" (built in) first
  for (const auto& origin : origins) {
    std::cout << mxr::describe_origin(origin) << ":\n";
    for (const auto* t : all)
      if (t->origin == origin) std::printf("  %-24s %s\n", t->spec.type.c_str(), t->spec.doc.c_str());
  }
  return kOk;
}

// A node type, or graph:FILE (a graph file used as a node: what it declares).
int describe(const mxr::Registry& registry, const std::string& type, bool as_json) {
  mxr::NodeType part;
  const mxr::NodeType* t = registry.find(type);
  if (!t && mxr::is_graph_type(type)) {
    try {
      part.spec = mxr::load_graph_part(type.substr(std::string(mxr::kGraphTypePrefix).size()), registry);
    } catch (const mxr::GraphError& e) {
      for (const auto& m : e.messages()) std::cerr << m << '\n';
      return kInvalid;
    }
    part.spec.type = type;
    t = &part;
  }
  if (!t) {
    std::cerr << "graphrun: unknown node type '" << type << "' (graphrun nodes lists them)\n";
    return kInvalid;
  }
  if (as_json) {
    std::cout << (t == &part ? t->spec.describe() : describe_with_origin(*t)).dump(2) << '\n';
    return kOk;
  }
  std::cout << t->spec.type << ": " << t->spec.doc << "\n";
  if (!t->origin.empty()) std::cout << "from " << mxr::describe_origin(t->origin) << "\n";
  std::cout << "\ninputs:\n";
  for (const auto& in : t->spec.inputs)
    std::printf("  %-16s %-14s %s%s%s\n", in.name.c_str(), in.type.c_str(), in.required ? "" : "(optional) ",
                in.sync == mxr::Sync::Latest ? "(latest) " : "", in.doc.c_str());
  std::cout << "outputs:\n";
  for (const auto& out : t->spec.outputs)
    std::printf("  %-16s %-14s %s%s\n", out.name.c_str(), out.type.c_str(), out.doc.c_str(),
                out.type_param.empty() ? "" : (" (type set by " + out.type_param + ")").c_str());
  std::cout << "params:\n";
  for (const auto& p : t->spec.params) {
    std::string range;
    if (p.min || p.max)
      range = " [" + (p.min ? mxr::json(*p.min).dump() : std::string("-inf")) + ", " +
              (p.max ? mxr::json(*p.max).dump() : std::string("inf")) + "]";
    if (!p.choices.empty()) range = " " + mxr::json(p.choices).dump();
    std::printf("  %-20s %-8s default %s%s%s\n      %s\n", p.name.c_str(), mxr::to_string(p.kind),
                p.required() ? "(required)" : p.default_value.dump().c_str(), range.c_str(),
                p.unit.empty() ? "" : (" " + p.unit).c_str(), p.doc.c_str());
  }
  return kOk;
}

int dot(const mxr::Registry& registry, const std::string& file) {
  mxr::Graph g;
  try {
    g = mxr::load_graph_file(file, registry);
  } catch (const mxr::GraphError& e) {
    for (const auto& m : e.messages()) std::cerr << m << '\n';
    return kInvalid;
  }
  std::cout << "digraph \"" << (g.name.empty() ? file : g.name) << "\" {\n  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n";
  for (std::size_t p = 0; p < g.partitions.size(); ++p) {
    std::cout << "  subgraph cluster_" << p << " {\n    label=\"" << g.partitions[p].name
              << (g.partitions[p].main_thread ? " (main thread)" : "") << "\";\n";
    // The nodes of a graph file used as a node (ID/INNER) in a box of their own.
    std::vector<std::string> used;
    for (const auto& n : g.nodes) {
      if (n.partition != static_cast<int>(p)) continue;
      const auto slash = n.id.find('/');
      if (slash == std::string::npos)
        std::cout << "    \"" << n.id << "\" [label=\"" << n.id << "\\n" << n.type->spec.type << "\"];\n";
      else if (std::find(used.begin(), used.end(), n.id.substr(0, slash)) == used.end())
        used.push_back(n.id.substr(0, slash));
    }
    for (std::size_t u = 0; u < used.size(); ++u) {
      std::string type;
      for (const auto& n : g.document["nodes"])
        if (n.value("id", mxr::json()) == mxr::json(used[u])) type = n.value("type", "");
      std::cout << "    subgraph cluster_" << p << "_" << u << " {\n      label=\"" << used[u] << "\\n" << type << "\";\n";
      for (const auto& n : g.nodes)
        if (n.partition == static_cast<int>(p) && n.id.rfind(used[u] + "/", 0) == 0)
          std::cout << "      \"" << n.id << "\" [label=\"" << n.id.substr(used[u].size() + 1) << "\\n" << n.type->spec.type << "\"];\n";
      std::cout << "    }\n";
    }
    std::cout << "  }\n";
  }
  for (const auto& e : g.edges)
    std::cout << "  \"" << g.nodes[e.from.node].id << "\" -> \"" << g.nodes[e.to.node].id << "\" [label=\""
              << g.nodes[e.from.node].type->spec.outputs[e.from.port].name << " -> "
              << g.nodes[e.to.node].type->spec.inputs[e.to.port].name << "\\n" << e.type
              << (e.queue.policy == mxr::QueuePolicy::Block ? "" : std::string(" ") + mxr::to_string(e.queue.policy))
              << "\"];\n";
  std::cout << "}\n";
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  mxr::tune_heap_for_long_runs();
  mxr::use_partition_parallel_for();
  install_interrupt_handler();

  CLI::App app{"graphrun: run and inspect mxr dataflow graphs"};
  app.require_subcommand(1);
  std::vector<std::string> plugins;
  app.add_option("--plugin", plugins, "load node types from a plugin FILE (repeatable; also MXR_PLUGIN_PATH)");
  app.fallthrough();  // inherited by the subcommands: --plugin may also follow one
  RunArgs r;
  auto* run_cmd = app.add_subcommand("run", "run a graph");
  run_cmd->add_option("graph", r.graph, "graph file")->required();
  run_cmd->add_option("--set", r.sets, "override a param: ID.PARAM=VALUE (JSON, else a string)");
  run_cmd->add_option("--frames", r.frames, "cap every source at N frames")->check(CLI::NonNegativeNumber);
  run_cmd->add_flag("--stats", r.stats, "print per-node and per-edge statistics");
  run_cmd->add_option("--stats-json", r.stats_json, "write statistics as JSON to FILE");
  run_cmd->add_option("--trace", r.trace, "stream Chrome trace events to FILE as the graph runs (Perfetto)");
  run_cmd->add_flag("--quiet", r.quiet, "no progress or summary on stderr; log errors only");
  run_cmd->add_option("--log-level", r.log_level, "trace, debug, info, warn, error or off (default: MXR_LOG_LEVEL, else info)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  run_cmd->add_option("--log-file", r.log_file, "also write the log to FILE");

  std::vector<std::string> files;
  auto* validate_cmd = app.add_subcommand("validate", "check graph files without running them");
  validate_cmd->add_option("graphs", files, "graph files")->required();
  std::vector<std::string> validate_sets;
  validate_cmd->add_option("--set", validate_sets, "override a param as run --set does: ID.PARAM=VALUE");

  std::vector<std::string> fmt_files;
  bool fmt_check = false;
  auto* fmt_cmd = app.add_subcommand("fmt", "rewrite graph files in the canonical layout (- : stdin to stdout)");
  fmt_cmd->add_option("graphs", fmt_files, "graph files")->required();
  fmt_cmd->add_flag("--check", fmt_check, "write nothing; name the files not in the layout, exit 1");

  mxr::serve::Options so;
  so.web_dir = MXR_WEB_DIR;
  auto* serve_cmd = app.add_subcommand("serve", "the browser editor on a graph file (loopback, port 8420)");
  serve_cmd->add_option("graph", so.graph, "graph file to open (none: a new graph in this folder)");
  serve_cmd->add_option("--port", so.port, "TCP port (0: any free one)")->check(CLI::Range(0, 65535));
  serve_cmd->add_option("--host", so.host, "address to listen on; anything but loopback is logged as a warning");
  serve_cmd->add_option("--web", so.web_dir, "the built front end")->capture_default_str();

  bool as_json = false;
  auto* nodes_cmd = app.add_subcommand("nodes", "list node types");
  nodes_cmd->add_flag("--json", as_json, "as JSON");

  std::string type;
  auto* describe_cmd = app.add_subcommand("describe", "ports and params of a node type");
  describe_cmd->add_option("type", type, "node type, or graph:FILE for a graph file used as a node")->required();
  describe_cmd->add_flag("--json", as_json, "as JSON");

  std::string dot_file;
  auto* dot_cmd = app.add_subcommand("dot", "the graph in Graphviz dot");
  dot_cmd->add_option("graph", dot_file, "graph file")->required();

  bool base = false;
  auto* schema_cmd = app.add_subcommand("schema", "JSON Schema of graph files, with every node's params");
  schema_cmd->add_flag("--base", base, "only the file format (what schemas/graph.schema.json holds)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kInvalid;
  }
  // mxr's node types, then MXR_PLUGIN_PATH's plugins, then --plugin's.
  mxr::Registry registry;
  mxr::register_all(registry);
  try {
    std::vector<std::string> plugin_files;
    if (const char* path = std::getenv("MXR_PLUGIN_PATH")) plugin_files = mxr::plugin_search_path(path);
    plugin_files.insert(plugin_files.end(), plugins.begin(), plugins.end());
    mxr::load_plugins(registry, plugin_files);
  } catch (const mxr::Error& e) {
    std::cerr << e.what() << '\n';
    return kInvalid;
  }
  try {
    if (*run_cmd) return run(registry, r);
    if (*validate_cmd) return validate(registry, files, validate_sets);
    if (*fmt_cmd) return format_files(fmt_files, fmt_check);
    if (*serve_cmd) return mxr::serve::serve(so, registry, g_interrupts);
    if (*nodes_cmd) return list_nodes(registry, as_json);
    if (*describe_cmd) return describe(registry, type, as_json);
    if (*dot_cmd) return dot(registry, dot_file);
    if (*schema_cmd) {
      std::cout << mxr::graph_schema(base ? nullptr : &registry).dump(2) << '\n';
      return kOk;
    }
  } catch (const std::exception& e) {
    std::cerr << "graphrun: " << e.what() << '\n';
    return kRuntimeFailure;
  }
  return kInvalid;
}
