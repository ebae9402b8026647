#include "runtime/graph.hpp"

#include <algorithm>
#include <cctype>
#include <optional>
#include <tuple>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "runtime/json_pos.hpp"

namespace mxr {

const char* to_string(QueuePolicy policy) {
  switch (policy) {
    case QueuePolicy::Block: return "block";
    case QueuePolicy::DropOldest: return "drop_oldest";
    case QueuePolicy::Latest: return "latest";
  }
  return "?";
}

int Graph::find_node(const std::string& id) const {
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].id == id) return static_cast<int>(i);
  return -1;
}

std::string Graph::port_name(Endpoint e, bool output) const {
  const NodeInstance& n = nodes[e.node];
  const auto& ports = output ? n.type->spec.outputs : n.type->spec.inputs;
  return n.id + "." + ports[e.port].name;
}

std::string Graph::output_type(Endpoint e) const {
  const NodeInstance& n = nodes[e.node];
  const PortSpec& out = n.type->spec.outputs[e.port];
  if (out.type_param.empty() || !n.params.all().contains(out.type_param)) return out.type;
  return out.type_by_value.at(n.params.raw(out.type_param).get<std::string>());
}

namespace {

std::string join_messages(const std::vector<std::string>& messages) {
  std::string out;
  for (const auto& m : messages) out += (out.empty() ? "" : "\n") + m;
  return out;
}

// Edit distance, for "did you mean" hints on misspelt names.
std::size_t distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string hint(const std::string& got, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_d = 3;  // only close matches
  for (const auto& k : known) {
    // The distance is at least the difference in length: skip the quadratic work then.
    const std::size_t gap = got.size() > k.size() ? got.size() - k.size() : k.size() - got.size();
    if (gap >= best_d) continue;
    if (std::size_t d = distance(got, k); d < best_d) best_d = d, best = k;
  }
  if (!best.empty()) return " (did you mean '" + best + "'?)";
  constexpr std::size_t kListed = 12;  // a graph of thousands of nodes lists a few ids
  std::string list;
  for (std::size_t i = 0; i < known.size() && i < kListed; ++i) list += (list.empty() ? "" : ", ") + known[i];
  if (known.size() > kListed) list += ", ... (" + std::to_string(known.size()) + " in all)";
  return known.empty() ? "" : " (expected one of: " + list + ")";
}

// As the JSON library defines it: --set values come from the command line as bytes.
bool valid_utf8(const std::string& s) {
  try {
    (void)json(s).dump();
    return true;
  } catch (const json::type_error&) {
    return false;
  }
}

std::string type_of(const json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  return "null";
}

}  // namespace

GraphError::GraphError(std::vector<std::string> messages, std::vector<GraphProblem> problems)
    : Error(join_messages(messages)), messages_(std::move(messages)), problems_(std::move(problems)) {}

GraphError json_syntax_error(const JsonSyntaxError& e, std::string_view text, const std::string& file) {
  TextPos p = position_of(text, e.offset);
  return GraphError({file + ":" + std::to_string(p.line) + ":" + std::to_string(p.col) + ": " +
                     (e.pointer.empty() ? "/" : e.pointer) + ": " + e.message},
                    {{e.pointer, "", p.line, p.col, e.message}});
}

Params validate_params(const NodeSpec& spec, const json& given, const std::string& pointer,
                       std::vector<Diagnostic>& problems, const std::string& base_dir,
                       const std::set<std::string>& cwd_relative) {
  json values = json::object();
  if (!given.is_object()) {
    problems.push_back({pointer, "", "", "params must be an object, got " + type_of(given), false});
    return Params(values, base_dir);
  }
  std::size_t problems_before = problems.size();
  std::vector<std::string> names;
  for (const auto& p : spec.params) names.push_back(p.name);
  for (const auto& [key, value] : given.items()) {
    if (!spec.find_param(key))
      problems.push_back({pointer + "/" + pointer_token(key), "", "",
                          "unknown param '" + key + "' for " + spec.type + hint(key, names), true});
  }
  for (const ParamSpec& p : spec.params) {
    auto it = given.find(p.name);
    if (it == given.end()) {
      if (p.required())
        problems.push_back({pointer, "", "", "missing required param '" + p.name + "' (" + to_string(p.kind) + ")", false});
      else
        values[p.name] = p.default_value;
      continue;
    }
    if (std::string err = p.validate(*it); !err.empty())
      problems.push_back({pointer + "/" + pointer_token(p.name), "", "", err, false});
    else if (p.kind == ParamKind::InputPath && !cwd_relative.count(p.name))
      values[p.name] = resolve_input_path(it->get<std::string>(), base_dir);
    else
      values[p.name] = *it;
  }
  Params params(std::move(values), base_dir);
  // Rules across params read valid values only.
  if (problems.size() == problems_before)
    for (const ParamRule& r : spec.rules) {
      std::string err;
      try {
        err = r.check(params);
      } catch (const std::exception& e) {
        err = e.what();
      }
      if (!err.empty())
        problems.push_back({r.param.empty() ? pointer : pointer + "/" + pointer_token(r.param), "", "", err, false});
    }
  return params;
}

std::optional<std::string> read_graph_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  if (!in && !in.eof()) return std::nullopt;
  return s.str();
}

bool is_graph_part(const json& document) {
  return document.is_object() && (document.contains("inputs") || document.contains("outputs") || document.contains("params"));
}

namespace {

// What one load shares with the loads of the graph files it uses.
struct Includes {
  const GraphReader& read;
  std::vector<std::string> stack;  // the files being loaded, outermost first
  int count = 0;                   // graph files read so far
};

// A used graph file on the include stack while it loads.
class IncludeScope {
 public:
  IncludeScope(Includes& includes, std::string path) : includes_(includes) { includes_.stack.push_back(std::move(path)); }
  ~IncludeScope() { includes_.stack.pop_back(); }
  IncludeScope(const IncludeScope&) = delete;
  IncludeScope& operator=(const IncludeScope&) = delete;

 private:
  Includes& includes_;
};

// The file a "graph:FILE" type names, read, or why it was not.
struct PartFile {
  std::string path, text;
  std::string refused;  // "" when read
};

// A value given to a node's param from outside its file: by --set, or by the node that
// uses the file (through a declared param).
struct Override {
  std::string id, param;
  json value;
  std::string where;  // "--set cam.count=3", "graphs/hand_ar.json:40:22"
  std::string error;  // a --set that names no param: reported in its turn
};

// A graph file as a node: its interface, in terms of the spliced nodes.
struct Part {
  Graph graph;
  NodeSpec spec;
  std::map<std::string, std::vector<Endpoint>> inputs;
  std::map<std::string, Endpoint> outputs;
};

class Loader {
 public:
  Loader(std::string_view text, std::string file, const Registry& registry, Includes& includes, bool as_part = false)
      : text_(text), registry_(registry), includes_(includes), as_part_(as_part),
        base_dir_(std::filesystem::path(file).parent_path().string()) {
    graph_.file = std::move(file);
    graph_.port_types = &registry.port_types();
  }

  Graph load(const std::vector<std::string>& overrides) {
    parse();
    declared_params();
    apply_overrides(parse_sets(overrides));
    check();
    throw_if_problems();
    return std::move(graph_);
  }

  // As a node of another graph: first the params it declares (kind, range and default
  // from the inner params they set), then, given the using node's values, the nodes.
  std::vector<ParamSpec> parse_part() {
    parse();
    return declared_params();
  }
  Part load_part(const std::vector<Override>& values) {
    apply_overrides(values);
    check();
    throw_if_problems();
    Part part{std::move(graph_), NodeSpec(), std::move(declared_inputs_), std::move(declared_outputs_)};
    part.spec = std::move(interface_);
    return part;
  }

 private:
  void parse() {
    JsonSyntaxError error;
    std::optional<json> doc = parse_json(text_, error);
    if (!doc) throw json_syntax_error(error, text_, graph_.file);
    graph_.document = std::move(*doc);
    positions_.emplace(text_);
    for (const auto& d : positions_->duplicates())
      key_problem(d.pointer, "key written twice (first at " + std::to_string(d.first.line) + ":" +
                                 std::to_string(d.first.col) + "); JSON keeps only the last");
  }

  void throw_if_problems() {
    if (!problems_.empty() || !override_errors_.empty()) {
      auto [messages, located] = format_all();
      throw GraphError(std::move(messages), std::move(located));
    }
  }

  void problem(std::string pointer, std::string message, std::string node_id = "", std::string node_type = "") {
    problems_.push_back({std::move(pointer), std::move(node_id), std::move(node_type), std::move(message), false});
  }
  void key_problem(std::string pointer, std::string message, std::string node_id = "", std::string node_type = "") {
    problems_.push_back({std::move(pointer), std::move(node_id), std::move(node_type), std::move(message), true});
  }
  // Problems about node n of graph_.nodes.
  void node_problem(int n, std::string pointer, std::string message) {
    problem(std::move(pointer), std::move(message), graph_.nodes[n].id, graph_.nodes[n].type->spec.type);
  }

  std::vector<Override> parse_sets(const std::vector<std::string>& overrides) {
    std::vector<Override> out;
    for (const std::string& o : overrides) {
      auto eq = o.find('='), dot = o.find('.');
      if (eq == std::string::npos || dot == std::string::npos || dot > eq) {
        out.push_back({"", "", json(), "", "--set " + o + ": expected ID.PARAM=VALUE"});
        continue;
      }
      if (!valid_utf8(o)) {
        out.push_back({"", "", json(), "", "--set " + show_json(json(o)) + ": not valid UTF-8"});
        continue;
      }
      std::string id = o.substr(0, dot), param = o.substr(dot + 1, eq - dot - 1), text = o.substr(eq + 1);
      JsonSyntaxError not_json;
      out.push_back({id, param, parse_json(text, not_json).value_or(json(text)), "--set " + o, ""});
    }
    return out;
  }

  // ID.type=graph:FILE puts a graph file in the node's place (cameras for the synthetic
  // source); FILE is relative to the working directory, as --set paths are.
  static bool replaces_type(const Override& o) {
    return o.param == "type" && o.value.is_string() && is_graph_type(o.value.get<std::string>());
  }

  void apply_overrides(const std::vector<Override>& overrides) {
    json& doc = graph_.document;
    for (const Override& o : overrides) {
      if (!o.error.empty()) {
        override_errors_.push_back(o.error);
        continue;
      }
      bool found = false;
      if (doc.is_object() && doc.contains("nodes") && doc["nodes"].is_array()) {
        for (std::size_t i = 0; i < doc["nodes"].size(); ++i) {
          json& n = doc["nodes"][i];
          if (n.is_object() && n.value("id", json()) == json(o.id) && replaces_type(o)) {
            n["type"] = o.value;
            overridden_["/nodes/" + std::to_string(i) + "/type"] = o.where;
            found = true;
          } else if (n.is_object() && n.value("id", json()) == json(o.id)) {
            if (!n.contains("params")) n["params"] = json::object();
            if (n["params"].is_object()) n["params"][o.param] = o.value;
            overridden_["/nodes/" + std::to_string(i) + "/params/" + pointer_token(o.param)] = o.where;
            set_params_[i].insert(o.param);
            found = true;
          }
        }
      }
      if (!found) override_errors_.push_back(o.where + ": no node '" + o.id + "' in the graph");
    }
  }

  void check() {
    const json& doc = graph_.document;
    if (!doc.is_object()) return problem("", "a graph file is a JSON object, got " + type_of(doc));
    static const std::vector<std::string> top = {"$schema", "format", "version", "name", "doc", "inputs", "outputs",
                                                 "params", "partitions", "nodes", "edges", "ui"};
    for (const auto& [key, v] : doc.items())
      if (std::find(top.begin(), top.end(), key) == top.end())
        key_problem("/" + pointer_token(key), "unknown key '" + key + "'" + hint(key, top));
    if (doc.value("format", json()) != json("mxr.graph"))
      problem("/format", "expected \"mxr.graph\", got " + (doc.contains("format") ? show_json(doc["format"]) : std::string("nothing")));
    if (doc.value("version", json()) != json(1))
      problem("/version", "expected version 1, got " + (doc.contains("version") ? show_json(doc["version"]) : std::string("nothing")));
    for (const char* key : {"name", "doc"})
      if (doc.contains(key) && !doc[key].is_string()) problem(std::string("/") + key, "expected a string, got " + type_of(doc[key]));
      else if (doc.contains(key)) (key[0] == 'n' ? graph_.name : graph_.doc) = doc[key].get<std::string>();
    if (as_part_ && doc.contains("partitions"))
      problem("/partitions", "a graph used as a node runs in that node's partition; it declares none");
    check_partitions();
    check_nodes();
    check_edges();
    check_interface();
    resolve_types();
    for (PortSpec& out : interface_.outputs)
      if (const Endpoint e = declared_outputs_[out.name]; out.type == kAnyType && !fed_[e.node].empty()) out.type = fed_[e.node];
    check_inputs_connected();
    check_cycles();
  }

  void check_partitions() {
    const json& doc = graph_.document;
    if (doc.contains("partitions")) {
      const json& ps = doc["partitions"];
      if (!ps.is_object()) {
        problem("/partitions", "expected an object of partitions, got " + type_of(ps));
      } else {
        for (const auto& [name, p] : ps.items()) {
          std::string ptr = "/partitions/" + pointer_token(name);
          PartitionSpec spec{name, 0, false};
          if (!p.is_object()) {
            problem(ptr, "expected an object, got " + type_of(p));
            continue;
          }
          for (const auto& [key, v] : p.items()) {
            if (key == "threads") {
              if (auto n = json_int(v, 1, kMaxThreads))
                spec.threads = *n;
              else
                problem(ptr + "/threads", "expected an integer in [1, " + std::to_string(kMaxThreads) + "], got " + show_json(v));
            } else if (key == "main_thread") {
              if (!v.is_boolean()) problem(ptr + "/main_thread", "expected a boolean, got " + show_json(v));
              else spec.main_thread = v.get<bool>();
            } else if (key != "doc") {
              key_problem(ptr + "/" + pointer_token(key), "unknown key '" + key + "'" + hint(key, {"threads", "main_thread", "doc"}));
            }
          }
          if (spec.main_thread && p.contains("threads"))
            problem(ptr + "/threads", "a main_thread partition runs on the main thread only; drop 'threads'");
          if (spec.main_thread && main_partition_ >= 0)
            problem(ptr + "/main_thread", "at most one main-thread partition (already: '" +
                                               graph_.partitions[main_partition_].name + "')");
          if (spec.main_thread && main_partition_ < 0) main_partition_ = static_cast<int>(graph_.partitions.size());
          graph_.partitions.push_back(spec);
        }
      }
    }
  }

  int partition_index(const std::string& name) {
    for (std::size_t i = 0; i < graph_.partitions.size(); ++i)
      if (graph_.partitions[i].name == name) return static_cast<int>(i);
    return -1;
  }

  void check_nodes() {
    const json& doc = graph_.document;
    if (!doc.contains("nodes")) return problem("", "missing key 'nodes'");
    if (!doc["nodes"].is_array()) return problem("/nodes", "expected an array, got " + type_of(doc["nodes"]));
    std::vector<std::string> types;
    for (const NodeType* t : registry_.all()) types.push_back(t->spec.type);
    std::map<std::string, std::string> seen;  // id -> pointer
    const json& nodes = doc["nodes"];
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      std::string ptr = "/nodes/" + std::to_string(i);
      const json& n = nodes[i];
      if (!n.is_object()) {
        problem(ptr, "expected a node object, got " + type_of(n));
        continue;
      }
      NodeInstance inst;
      inst.pointer = ptr;
      std::string tname;  // the type, when it is a known one
      bool is_part = false;  // "graph:FILE"
      if (!n.contains("type") || !n["type"].is_string()) {
        problem(ptr, "a node needs a string 'type'");
      } else {
        std::string t = n["type"].get<std::string>();
        is_part = is_graph_type(t);
        inst.type = is_part ? nullptr : registry_.find(t);
        if (inst.type || is_part) tname = t;
      }
      std::string& id = inst.id;
      bool duplicate = false;
      if (!n.contains("id") || !n["id"].is_string() || n["id"].get<std::string>().empty()) {
        problem(ptr, "a node needs a non-empty string 'id'", "", tname);
      } else {
        id = n["id"].get<std::string>();
        declared_ids_.insert(id);
        bool ok = std::all_of(id.begin(), id.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; });
        if (!ok) problem(ptr + "/id", "node ids use letters, digits, '_' and '-' (got \"" + id + "\")", id, tname);
        if (auto it = seen.find(id); it != seen.end()) {
          problem(ptr + "/id", "duplicate node id (first at " + location(it->second) + ")", id, tname);
          duplicate = true;
        } else {
          seen[id] = ptr + "/id";
        }
      }
      if (n.contains("type") && n["type"].is_string() && !inst.type && !is_part) {
        std::string t = n["type"].get<std::string>();
        problem(ptr + "/type", "unknown node type '" + t + "'" + hint(t, types), id);
      }
      for (const auto& [key, v] : n.items()) {
        static const std::vector<std::string> keys = {"id", "type", "partition", "params", "on_error", "ui", "doc"};
        if (std::find(keys.begin(), keys.end(), key) == keys.end())
          key_problem(ptr + "/" + pointer_token(key), "unknown key '" + key + "'" + hint(key, keys), id, tname);
      }
      if (n.contains("partition") && as_part_) {
        problem(ptr + "/partition", "a graph used as a node runs in that node's partition; its nodes name none", id, tname);
        inst.partition = default_partition();
      } else if (n.contains("partition")) {
        const json& p = n["partition"];
        int idx = p.is_string() ? partition_index(p.get<std::string>()) : -1;
        std::vector<std::string> names;
        for (const auto& ps : graph_.partitions) names.push_back(ps.name);
        if (idx < 0)
          problem(ptr + "/partition", "unknown partition " + show_json(p) + hint(p.is_string() ? p.get<std::string>() : "", names), id, tname);
        inst.partition = idx;
      } else {
        inst.partition = default_partition();
      }
      if (n.contains("on_error")) {
        const json& e = n["on_error"];
        if (e == json("skip")) inst.on_error = OnError::Skip;
        else if (e != json("stop")) problem(ptr + "/on_error", "expected \"stop\" or \"skip\", got " + show_json(e), id, tname);
      }
      if (inst.type) {
        std::vector<Diagnostic> ps;
        inst.params = validate_params(inst.type->spec, n.value("params", json::object()), ptr + "/params", ps,
                                      base_dir_, set_params_[i]);
        for (auto& d : ps)
          if (!(as_part_ && declared_required(id, d.message))) problems_.push_back({d.pointer, id, tname, d.message, d.at_key});
      }
      if (is_part) {
        if (!id.empty() && !duplicate && inst.partition >= 0) use_part(i, id, tname, inst.partition);
        continue;
      }
      // A node that cannot be built is left out, so that it causes no further errors.
      if (inst.type && !id.empty() && !duplicate && inst.partition >= 0) {
        node_index_[id] = static_cast<int>(graph_.nodes.size());
        node_ids_.push_back(id);
        graph_.nodes.push_back(std::move(inst));
        spliced_.push_back(false);
      }
    }
  }

  // Node `i` of the file, "type": "graph:FILE": the file's nodes spliced in as ID/...
  void use_part(std::size_t i, const std::string& id, const std::string& type, int partition) {
    const std::string ptr = "/nodes/" + std::to_string(i);
    auto fail = [&](const std::string& message) { problem(ptr + "/type", message, id, type); };
    if (type.size() == std::string_view(kGraphTypePrefix).size())
      return fail("expected graph:FILE, a graph file relative to this file's folder");
    const bool from_set = overridden_.count(ptr + "/type") > 0;
    const PartFile file = read_part(type, from_set ? "" : base_dir_);
    if (!file.refused.empty()) return fail(file.refused);
    IncludeScope scope(includes_, file.path);
    Loader inner(file.text, file.path, registry_, includes_, true);
    try {
      NodeSpec spec(type, "");
      spec.params = inner.parse_part();
      // The using node's params, checked here against what the file declares, reach the
      // inner nodes as overrides located in this file.
      std::vector<Diagnostic> ps;
      const json& n = graph_.document["nodes"][i];
      const json given = n.value("params", json::object());
      Params values = validate_params(spec, given, ptr + "/params", ps, base_dir_, set_params_[i]);
      for (auto& d : ps) problems_.push_back({d.pointer, id, type, d.message, d.at_key});
      std::vector<Override> overrides;
      if (ps.empty())
        for (const auto& [name, v] : given.items()) {
          const std::string where = location(ptr + "/params/" + pointer_token(name));
          for (const auto& [node, param] : inner.declared_targets(name)) overrides.push_back({node, param, values.raw(name), where, ""});
        }
      Part part = inner.load_part(overrides);
      part.spec.type = type;
      splice(id, ptr, partition, std::move(part));
    } catch (const GraphError& e) {
      for (const std::string& m : e.messages()) fail(m);
    }
  }

  void splice(const std::string& id, const std::string& ptr, int partition, Part part) {
    const int base = static_cast<int>(graph_.nodes.size());
    auto moved = [base](Endpoint e) { return Endpoint{e.node + base, e.port}; };
    for (NodeInstance& n : part.graph.nodes) {
      n.id = id + "/" + n.id;
      n.partition = partition;
      n.pointer = ptr;
      graph_.nodes.push_back(std::move(n));
      spliced_.push_back(true);
    }
    for (EdgeSpec e : part.graph.edges) {
      e.from = moved(e.from);
      e.to = moved(e.to);
      e.pointer = ptr;
      graph_.edges.push_back(std::move(e));
    }
    UsedPart& used = parts_[id];
    used.pointer = ptr;
    used.spec = std::move(part.spec);
    for (auto& [name, ends] : part.inputs)
      for (Endpoint e : ends) used.inputs[name].push_back(moved(e));
    for (auto& [name, e] : part.outputs) used.outputs[name] = moved(e);
    for (const auto& [name, e] : used.outputs) graph_.part_outputs[id + "." + name] = e;
    for (const auto& [name, ends] : used.inputs) graph_.part_inputs[id + "." + name] = ends;
    for (const auto& [name, e] : part.graph.part_outputs) graph_.part_outputs[id + "/" + name] = moved(e);
    for (const auto& [name, ends] : part.graph.part_inputs)
      for (Endpoint e : ends) graph_.part_inputs[id + "/" + name].push_back(moved(e));
    node_ids_.push_back(id);
  }

  // Nodes without a partition run in a pool named "default", one thread per core.
  int default_partition() {
    int idx = partition_index("default");
    if (idx >= 0) return idx;
    graph_.partitions.push_back({"default", 0, false});
    return static_cast<int>(graph_.partitions.size()) - 1;
  }

  // "node.port" -> the endpoints it stands for (an input of a used graph file may feed
  // several inner inputs); none, and what is wrong reported, when it names none.
  std::vector<Endpoint> endpoints(const json& v, const std::string& ptr, bool output) {
    if (!v.is_string()) {
      problem(ptr, "expected \"node.port\", got " + type_of(v));
      return {};
    }
    std::string s = v.get<std::string>();
    auto dot = s.find('.');
    if (dot == std::string::npos) {
      problem(ptr, "expected \"node.port\", got \"" + s + "\"");
      return {};
    }
    std::string id = s.substr(0, dot), port = s.substr(dot + 1);
    if (auto used = parts_.find(id); used != parts_.end()) {
      const UsedPart& u = used->second;
      if (output && u.outputs.count(port)) return {u.outputs.at(port)};
      if (!output && u.inputs.count(port)) return u.inputs.at(port);
      std::vector<std::string> names;
      for (const auto& p : output ? u.spec.outputs : u.spec.inputs) names.push_back(p.name);
      problem(ptr, std::string("has no ") + (output ? "output" : "input") + " '" + port + "'" +
                       (names.empty() ? std::string(" (it declares none)") : hint(port, names)),
              id, u.spec.type);
      return {};
    }
    auto found = node_index_.find(id);
    if (found == node_index_.end()) {
      // A node declared but left out has had its own error already.
      if (!declared_ids_.count(id)) problem(ptr, "unknown node '" + id + "'" + hint(id, node_ids_));
      return {};
    }
    const int node = found->second;
    const NodeSpec& spec = graph_.nodes[node].type->spec;
    const auto& ports = output ? spec.outputs : spec.inputs;
    for (std::size_t i = 0; i < ports.size(); ++i)
      if (ports[i].name == port) return {Endpoint{node, static_cast<int>(i)}};
    std::vector<std::string> names;
    for (const auto& p : ports) names.push_back(p.name);
    node_problem(node, ptr, std::string("has no ") + (output ? "output" : "input") + " '" + port + "'" +
                                (names.empty() ? std::string(" (it has none)") : hint(port, names)));
    return {};
  }

  void check_edges() {
    const json& doc = graph_.document;
    if (!doc.contains("edges")) return;
    if (!doc["edges"].is_array()) return problem("/edges", "expected an array, got " + type_of(doc["edges"]));
    const json& edges = doc["edges"];
    for (std::size_t i = 0; i < edges.size(); ++i) {
      std::string ptr = "/edges/" + std::to_string(i);
      const json& e = edges[i];
      if (!e.is_object()) {
        problem(ptr, "expected an edge object, got " + type_of(e));
        continue;
      }
      for (const auto& [key, v] : e.items()) {
        static const std::vector<std::string> keys = {"from", "to", "queue", "ui", "doc"};
        if (std::find(keys.begin(), keys.end(), key) == keys.end())
          key_problem(ptr + "/" + pointer_token(key), "unknown key '" + key + "'" + hint(key, keys));
      }
      EdgeSpec edge;
      edge.pointer = ptr;
      std::vector<Endpoint> from, to;
      if (!e.contains("from")) problem(ptr, "an edge needs 'from'");
      else from = endpoints(e["from"], ptr + "/from", true);
      if (!e.contains("to")) problem(ptr, "an edge needs 'to'");
      else to = endpoints(e["to"], ptr + "/to", false);
      if (e.contains("queue")) edge.queue = queue(e["queue"], ptr + "/queue");
      if (from.empty()) {
        // An edge from a node that had its own error still feeds its inputs.
        for (Endpoint t : to) broken_fed_.insert({t.node, t.port});
        continue;
      }
      edge.from = from[0];
      for (Endpoint t : to) {
        edge.to = t;
        graph_.edges.push_back(edge);
      }
    }
  }

  // "to": "node.x" or a list of them -> each with its pointer.
  std::vector<std::pair<std::string, std::string>> targets(const json& decl, const std::string& ptr, const char* key) {
    std::vector<std::pair<std::string, std::string>> out;
    if (!decl.is_object()) {
      problem(ptr, "expected an object {" + std::string(key) + ", doc}, got " + type_of(decl));
      return out;
    }
    for (const auto& [k, v] : decl.items())
      if (k != key && k != "doc") key_problem(ptr + "/" + pointer_token(k), "unknown key '" + k + "'" + hint(k, {key, "doc"}));
    if (decl.contains("doc") && !decl["doc"].is_string()) problem(ptr + "/doc", "expected a string, got " + type_of(decl["doc"]));
    const std::string at = ptr + "/" + key;
    if (!decl.contains(key)) {
      problem(ptr, "missing key '" + std::string(key) + "'");
    } else if (decl[key].is_string()) {
      out.push_back({decl[key].get<std::string>(), at});
    } else if (decl[key].is_array() && std::string(key) != "from" && !decl[key].empty()) {
      for (std::size_t k = 0; k < decl[key].size(); ++k) {
        if (decl[key][k].is_string()) out.push_back({decl[key][k].get<std::string>(), at + "/" + std::to_string(k)});
        else problem(at + "/" + std::to_string(k), "expected \"node.name\", got " + type_of(decl[key][k]));
      }
    } else {
      problem(at, std::string(key) == "from" ? "expected \"node.port\", got " + type_of(decl[key])
                                             : "expected \"node.name\" or a non-empty list of them, got " + show_json(decl[key]));
    }
    return out;
  }

  static std::string doc_of(const json& decl) {
    return decl.is_object() && decl.contains("doc") && decl["doc"].is_string() ? decl["doc"].get<std::string>() : "";
  }

  // The file's declared params: each an inner param it sets (a spec like that param's).
  std::vector<ParamSpec> declared_params() {
    std::vector<ParamSpec> out;
    const json& doc = graph_.document;
    if (!doc.is_object() || !doc.contains("params")) return out;
    if (!doc["params"].is_object()) {
      problem("/params", "expected an object of declared params, got " + type_of(doc["params"]));
      return out;
    }
    const json nodes = doc.contains("nodes") && doc["nodes"].is_array() ? doc["nodes"] : json::array();
    for (const auto& [name, decl] : doc["params"].items()) {
      const std::string ptr = "/params/" + pointer_token(name);
      std::optional<ParamSpec> spec;
      for (const auto& [target, at] : targets(decl, ptr, "to")) {
        auto dot = target.find('.');
        std::string id = target.substr(0, dot), param = dot == std::string::npos ? "" : target.substr(dot + 1);
        if (dot == std::string::npos) {
          problem(at, "expected \"node.param\", got \"" + target + "\"");
          continue;
        }
        const json* node = nullptr;
        for (const json& n : nodes)
          if (n.is_object() && n.value("id", json()) == json(id)) node = &n;
        const std::string type = node && node->contains("type") && (*node)["type"].is_string() ? (*node)["type"].get<std::string>() : "";
        const NodeType* t = registry_.find(type);
        std::optional<std::vector<ParamSpec>> used;  // a node that uses a graph file: what that declares
        if (!t && is_graph_type(type)) used = used_params(type);
        if (!t && !used) {
          // A used file that does not load is reported at its node.
          if (!is_graph_type(type)) problem(at, "no node '" + id + "' of a known type in this file");
          continue;
        }
        const std::vector<ParamSpec>& params = t ? t->spec.params : *used;
        const ParamSpec* p = nullptr;
        for (const ParamSpec& q : params)
          if (q.name == param) p = &q;
        if (!p) {
          std::vector<std::string> names;
          for (const auto& q : params) names.push_back(q.name);
          problem(at, "node '" + id + "' (" + type + ") has no param '" + param + "'" + hint(param, names));
          continue;
        }
        if (!spec) {
          spec = *p;
          spec->name = name;
          if (std::string d = doc_of(decl); !d.empty()) spec->doc = d;
          const json given = node->value("params", json::object());
          if (given.is_object() && given.contains(param)) spec->default_value = given[param];
        } else if (spec->kind != p->kind) {
          problem(at, "'" + target + "' is " + to_string(p->kind) + ", the param's first target " + to_string(spec->kind));
          continue;
        }
        declared_params_[name].push_back({id, param});
      }
      if (spec) out.push_back(std::move(*spec));
    }
    declared_params_specs_ = out;
    return out;
  }

 public:
  const std::vector<std::pair<std::string, std::string>>& declared_targets(const std::string& param) {
    return declared_params_[param];
  }

 private:
  // A required inner param that a declared param sets, in a file used as a node: the
  // using node must give it, and is told so there.
  bool declared_required(const std::string& node, const std::string& message) const {
    for (const auto& [name, targets] : declared_params_)
      for (const auto& [id, param] : targets)
        if (id == node && message.rfind("missing required param '" + param + "'", 0) == 0) return true;
    return false;
  }

  // The graph file `type` names, FILE relative to `base`, read for a load inside it, or
  // why not: a file that uses itself, nesting or reading too much, a file not readable.
  PartFile read_part(const std::string& type, const std::string& base) {
    PartFile f;
    f.path = std::filesystem::path(resolve_input_path(type.substr(std::string_view(kGraphTypePrefix).size()), base))
                 .lexically_normal().string();
    std::string chain;
    for (const std::string& s : includes_.stack) chain += s + " -> ";
    chain += f.path;
    if (std::find(includes_.stack.begin(), includes_.stack.end(), f.path) != includes_.stack.end())
      f.refused = "a graph file that uses itself: " + chain;
    else if (includes_.stack.size() > static_cast<std::size_t>(kMaxGraphNesting))
      f.refused = "graph files nest at most " + std::to_string(kMaxGraphNesting) + " deep: " + chain;
    else if (++includes_.count > kMaxGraphIncludes)
      f.refused = "one graph reads at most " + std::to_string(kMaxGraphIncludes) + " graph files in all";
    else if (std::optional<std::string> text = includes_.read(f.path))
      f.text = std::move(*text);
    else
      f.refused = "cannot open graph file '" + f.path + "'";
    return f;
  }

  // The params a graph file used by one of this file's nodes declares, read once per file;
  // nothing where it does not load (its node reports why).
  const std::optional<std::vector<ParamSpec>>& used_params(const std::string& type) {
    if (auto known = used_params_.find(type); known != used_params_.end()) return known->second;
    std::optional<std::vector<ParamSpec>>& params = used_params_[type];
    const PartFile file = read_part(type, base_dir_);
    if (!file.refused.empty()) return params;
    IncludeScope scope(includes_, file.path);
    try {
      params = Loader(file.text, file.path, registry_, includes_, true).parse_part();
    } catch (const GraphError&) {
    }
    return params;
  }

  // The declared inputs and outputs: inner ports, their types those of the ports.
  void check_interface() {
    const json& doc = graph_.document;
    interface_ = NodeSpec(kGraphTypePrefix + graph_.file, graph_.doc);
    for (const ParamSpec& p : declared_params_specs_) interface_.params.push_back(p);
    auto valid_name = [this](const std::string& name, const std::string& ptr) {
      bool ok = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
      });
      if (!ok) key_problem(ptr, "port names use letters, digits and '_' (got " + show_json(json(name)) + ")");
      return ok;
    };
    if (doc.contains("inputs")) {
      if (!as_part_)
        problem("/inputs", "a graph with inputs runs only as a node of another graph (\"type\": \"graph:FILE\")");
      if (!doc["inputs"].is_object()) return problem("/inputs", "expected an object of declared inputs, got " + type_of(doc["inputs"]));
      for (const auto& [name, decl] : doc["inputs"].items()) {
        const std::string ptr = "/inputs/" + pointer_token(name);
        if (!valid_name(name, ptr)) continue;
        PortSpec port;
        port.name = name;
        port.doc = doc_of(decl);
        port.required = false;
        for (const auto& [target, at] : targets(decl, ptr, "to"))
          for (Endpoint e : endpoints(json(target), at, false)) {
            if (auto [it, fresh] = declared_targets_.emplace(std::make_pair(e.node, e.port), at); !fresh)
              problem(at, "input " + graph_.port_name(e, false) + " is declared already (at " + location(it->second) + ")");
            const PortSpec& in = graph_.nodes[e.node].type->spec.inputs[e.port];
            if (declared_inputs_[name].empty()) port.type = in.type, port.cpp_type = in.cpp_type;
            port.required = port.required || in.required;
            declared_inputs_[name].push_back(e);
          }
        if (!declared_inputs_[name].empty()) interface_.inputs.push_back(port);
      }
    }
    if (doc.contains("outputs")) {
      if (!doc["outputs"].is_object()) return problem("/outputs", "expected an object of declared outputs, got " + type_of(doc["outputs"]));
      for (const auto& [name, decl] : doc["outputs"].items()) {
        const std::string ptr = "/outputs/" + pointer_token(name);
        if (!valid_name(name, ptr)) continue;
        for (const auto& [source, at] : targets(decl, ptr, "from"))
          for (Endpoint e : endpoints(json(source), at, true)) {
            PortSpec port = graph_.nodes[e.node].type->spec.outputs[e.port];
            port.name = name;
            port.doc = doc_of(decl).empty() ? port.doc : doc_of(decl);
            port.type = graph_.output_type(e);
            port.type_param.clear();
            declared_outputs_[name] = e;
            interface_.outputs.push_back(port);
          }
      }
    }
  }

  QueueSpec queue(const json& q, const std::string& ptr) {
    QueueSpec spec;
    if (!q.is_object()) {
      problem(ptr, "expected an object {capacity, policy}, got " + type_of(q));
      return spec;
    }
    for (const auto& [key, v] : q.items()) {
      if (key == "capacity") {
        if (auto n = json_int(v, 1, kMaxQueueCapacity)) spec.capacity = *n;
        else problem(ptr + "/capacity", "expected an integer in [1, " + std::to_string(kMaxQueueCapacity) + "], got " + show_json(v));
      } else if (key == "policy") {
        if (v == json("block")) spec.policy = QueuePolicy::Block;
        else if (v == json("drop_oldest")) spec.policy = QueuePolicy::DropOldest;
        else if (v == json("latest")) spec.policy = QueuePolicy::Latest;
        else problem(ptr + "/policy", "expected one of [block, drop_oldest, latest], got " + show_json(v));
      } else {
        key_problem(ptr + "/" + pointer_token(key), "unknown key '" + key + "'" + hint(key, {"capacity", "policy"}));
      }
    }
    if (spec.policy == QueuePolicy::Latest) {
      if (q.contains("capacity") && spec.capacity != 1)
        problem(ptr + "/capacity", "a 'latest' queue is a mailbox of capacity 1 (got " + std::to_string(spec.capacity) + ")");
      spec.capacity = 1;
    }
    return spec;
  }

  // `any` outputs take the type of what feeds the node's `any` inputs; then every edge
  // is checked.
  void resolve_types() {
    std::vector<std::string>& fed = fed_;  // type entering each node's `any` inputs
    fed.assign(graph_.nodes.size(), "");
    auto out_type = [&](const EdgeSpec& e) {
      std::string t = graph_.output_type(e.from);
      return t == kAnyType ? (fed[e.from.node].empty() ? std::string(kAnyType) : fed[e.from.node]) : t;
    };
    for (bool changed = true; changed;) {
      changed = false;
      for (const EdgeSpec& e : graph_.edges) {
        const PortSpec& in = graph_.nodes[e.to.node].type->spec.inputs[e.to.port];
        std::string t = out_type(e);
        if (in.type == kAnyType && t != kAnyType && fed[e.to.node].empty()) {
          fed[e.to.node] = t;
          changed = true;
        }
      }
    }
    for (EdgeSpec& e : graph_.edges) {
      e.type = out_type(e);
      const PortSpec& in = graph_.nodes[e.to.node].type->spec.inputs[e.to.port];
      if (!registry_.port_types().compatible(e.type, in.type))
        problem(e.pointer, "type mismatch: " + graph_.port_name(e.from, true) + " gives '" + e.type + "', " +
                               graph_.port_name(e.to, false) + " expects '" + in.type + "'",
                graph_.nodes[e.to.node].id, graph_.nodes[e.to.node].type->spec.type);
    }
  }

  void check_inputs_connected() {
    // Inputs declared as the file's own count as connected: the using graph feeds them.
    std::map<std::pair<int, int>, std::string> connected = declared_targets_;
    for (const EdgeSpec& e : graph_.edges) {
      auto key = std::make_pair(e.to.node, e.to.port);
      if (auto it = connected.find(key); it != connected.end())
        problem(e.pointer + "/to", "input " + graph_.port_name(e.to, false) + " is already connected (by " +
                                       location(it->second) + "); an input takes one edge",
                graph_.nodes[e.to.node].id, graph_.nodes[e.to.node].type->spec.type);
      else
        connected[key] = e.pointer;
    }
    for (const auto& [id, used] : parts_)
      for (const PortSpec& in : used.spec.inputs)
        if (const std::pair<int, int> first{used.inputs.at(in.name)[0].node, used.inputs.at(in.name)[0].port};
            in.required && !connected.count(first) && !broken_fed_.count(first))
          problem(used.pointer, "required input '" + in.name + "' (" + in.type + ") is not connected", id, used.spec.type);
    for (std::size_t n = 0; n < graph_.nodes.size(); ++n) {
      if (spliced_[n]) continue;  // checked in its own file; its declared inputs just above
      const NodeInstance& node = graph_.nodes[n];
      const auto& ins = node.type->spec.inputs;
      for (std::size_t p = 0; p < ins.size(); ++p)
        if (const std::pair<int, int> key{static_cast<int>(n), static_cast<int>(p)};
            ins[p].required && !connected.count(key) && !broken_fed_.count(key))
          node_problem(static_cast<int>(n), node.pointer, "required input '" + ins[p].name + "' (" + ins[p].type + ") is not connected");
    }
  }

  // A cycle is allowed only through a node that declares itself a delay.
  void check_cycles() {
    std::size_t n = graph_.nodes.size();
    std::vector<std::vector<int>> next(n);
    for (const EdgeSpec& e : graph_.edges)
      if (!graph_.nodes[e.from.node].type->spec.delay) next[e.from.node].push_back(e.to.node);
    // Depth first without recursion, so that a long chain cannot overflow the stack: `path`
    // holds the nodes being visited, each with the index of its next successor to try.
    std::vector<int> state(n, 0);  // 0 new, 1 on the path, 2 done
    std::vector<std::pair<int, std::size_t>> path;
    std::set<std::string> reported;
    for (std::size_t root = 0; root < n; ++root) {
      if (state[root] != 0) continue;
      state[root] = 1;
      path.push_back({static_cast<int>(root), 0});
      while (!path.empty()) {
        const int v = path.back().first;
        if (path.back().second == next[v].size()) {
          state[v] = 2;
          path.pop_back();
          continue;
        }
        const int w = next[v][path.back().second++];
        if (state[w] == 1) {
          std::string cycle;
          auto it = std::find_if(path.begin(), path.end(), [w](const auto& p) { return p.first == w; });
          for (; it != path.end(); ++it) cycle += graph_.nodes[it->first].id + " -> ";
          cycle += graph_.nodes[w].id;
          if (reported.insert(cycle).second)
            node_problem(w, graph_.nodes[w].pointer, "cycle " + cycle + " has no util.delay in it");
        } else if (state[w] == 0) {
          state[w] = 1;
          path.push_back({w, 0});
        }
      }
    }
  }

  TextPos position(const Diagnostic& d) const {
    return d.at_key ? positions_->key_at(d.pointer) : positions_->at(d.pointer);
  }

  std::string location(const std::string& pointer, bool at_key = false) const {
    if (auto it = overridden_.find(pointer); it != overridden_.end()) return it->second;
    TextPos p = at_key ? positions_->key_at(pointer) : positions_->at(pointer);
    return graph_.file + ":" + std::to_string(p.line) + ":" + std::to_string(p.col);
  }

  std::pair<std::vector<std::string>, std::vector<GraphProblem>> format_all() const {
    std::vector<std::string> out = override_errors_;
    std::vector<GraphProblem> located;
    for (const std::string& e : override_errors_) located.push_back({"", "", 0, 0, e});
    std::vector<const Diagnostic*> sorted;
    for (const auto& d : problems_) sorted.push_back(&d);
    std::stable_sort(sorted.begin(), sorted.end(), [&](const Diagnostic* a, const Diagnostic* b) {
      TextPos pa = position(*a), pb = position(*b);
      return std::tie(pa.line, pa.col) < std::tie(pb.line, pb.col);
    });
    for (const Diagnostic* d : sorted) {
      std::string where = location(d->pointer, d->at_key) + ": " + (d->pointer.empty() ? "/" : d->pointer) + ": ";
      if (!d->node_id.empty())
        where += "node '" + d->node_id + "'" + (d->node_type.empty() ? "" : " (" + d->node_type + ")") + ": ";
      out.push_back(where + d->message);
      TextPos p = overridden_.count(d->pointer) ? TextPos{0, 0} : position(*d);
      located.push_back({d->pointer, d->node_id, p.line, p.col, d->message});
    }
    return {out, located};
  }

  std::string_view text_;
  const Registry& registry_;
  Includes& includes_;
  bool as_part_ = false;  // loaded as a node of another graph
  Graph graph_;
  std::vector<bool> spliced_;  // per graph_.nodes: from a graph file this one uses
  std::vector<std::string> fed_;  // per graph_.nodes: the type entering its `any` inputs
  std::set<std::pair<int, int>> broken_fed_;  // inputs whose edge comes from a node left out
  struct UsedPart {
    std::string pointer;  // "/nodes/4"
    NodeSpec spec;
    std::map<std::string, std::vector<Endpoint>> inputs;
    std::map<std::string, Endpoint> outputs;
  };
  std::map<std::string, UsedPart> parts_;  // by node id
  std::map<std::string, std::optional<std::vector<ParamSpec>>> used_params_;  // by "graph:FILE"
  // What this file declares, for a graph that uses it.
  std::map<std::string, std::vector<std::pair<std::string, std::string>>> declared_params_;  // name -> (node, param)
  std::vector<ParamSpec> declared_params_specs_;
  std::map<std::string, std::vector<Endpoint>> declared_inputs_;
  std::map<std::string, Endpoint> declared_outputs_;
  std::map<std::pair<int, int>, std::string> declared_targets_;  // inner input -> its declaration
  NodeSpec interface_;
  std::optional<JsonPositions> positions_;
  std::vector<Diagnostic> problems_;
  std::vector<std::string> override_errors_;
  std::map<std::string, std::string> overridden_;  // pointer -> the --set that wrote it
  std::map<std::size_t, std::set<std::string>> set_params_;  // node index -> params given by --set
  std::set<std::string> declared_ids_;  // every string id in /nodes, built or not
  std::map<std::string, int> node_index_;  // id -> index in graph_.nodes
  std::vector<std::string> node_ids_;      // graph_.nodes' ids, for hints
  int main_partition_ = -1;
  std::string base_dir_;  // input paths in the file are relative to its folder
};

}  // namespace

Graph load_graph_text(std::string_view text, const std::string& file, const Registry& registry,
                      const std::vector<std::string>& overrides, const GraphReader& read) {
  Includes includes{read, {std::filesystem::path(file).lexically_normal().string()}};
  return Loader(text, file, registry, includes).load(overrides);
}

Graph load_graph_file(const std::string& path, const Registry& registry,
                      const std::vector<std::string>& overrides, const GraphReader& read) {
  std::optional<std::string> text = read(path);
  if (!text) throw GraphError({path + ": cannot open graph file"});
  return load_graph_text(*text, path, registry, overrides, read);
}

NodeSpec load_graph_part(const std::string& path, const Registry& registry, const GraphReader& read) {
  std::optional<std::string> text = read(path);
  if (!text) throw GraphError({path + ": cannot open graph file"});
  Includes includes{read, {std::filesystem::path(path).lexically_normal().string()}};
  Loader loader(*text, path, registry, includes, true);
  loader.parse_part();
  return loader.load_part({}).spec;
}

}  // namespace mxr
