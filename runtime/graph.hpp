// A graph file (`*.json`, format "mxr.graph" version 1), loaded and checked completely
// before anything runs. Every problem in a file is reported in one go, each as
//   graphs/ar.json:14:9: /nodes/3/params/num_disparities: node 'bm' (stereo.block_match): must be a multiple of 16 (got 60)
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/error.hpp"
#include "runtime/registry.hpp"

namespace mxr {

enum class QueuePolicy { Block, DropOldest, Latest };
const char* to_string(QueuePolicy policy);

inline constexpr int kDefaultQueueCapacity = 4;
// The most a graph file may ask for: a queue's slots are allocated when the run starts,
// and a pool starts all its threads.
inline constexpr int kMaxQueueCapacity = 1 << 16;
inline constexpr int kMaxThreads = 1024;

struct QueueSpec {
  int capacity = kDefaultQueueCapacity;
  QueuePolicy policy = QueuePolicy::Block;
};

struct PartitionSpec {
  std::string name;
  int threads = 0;  // pool size; 0 = one per core
  bool main_thread = false;
};

enum class OnError { Stop, Skip };

struct NodeInstance {
  std::string id;
  const NodeType* type = nullptr;
  int partition = 0;  // index into Graph::partitions
  Params params;
  OnError on_error = OnError::Stop;
  std::string pointer;  // "/nodes/3"
};

struct Endpoint {
  int node = -1;
  int port = -1;
};

struct EdgeSpec {
  Endpoint from, to;
  QueueSpec queue;
  std::string type;  // the port type that flows (resolved when a side is `any`)
  std::string pointer;
};

struct Graph {
  std::string file;  // as given, for messages
  std::string name, doc;
  std::vector<PartitionSpec> partitions;
  std::vector<NodeInstance> nodes;
  std::vector<EdgeSpec> edges;
  const PortTypeRegistry* port_types = nullptr;
  json document;  // the file as read (with --set applied), `ui` and all
  // The ports of the nodes that use a graph file ("hand.spheres", "cam/pair.left" inside
  // one), as the spliced nodes' ports they stand for: an output is one inner output, an
  // input feeds one inner input or more.
  std::map<std::string, Endpoint> part_outputs;
  std::map<std::string, std::vector<Endpoint>> part_inputs;

  int find_node(const std::string& id) const;
  std::string port_name(Endpoint e, bool output) const;  // "cam.left"
  // The port type of an output as this graph's params fix it.
  std::string output_type(Endpoint e) const;
};

// One problem of a graph file, located: what one line of GraphError::messages() says.
struct GraphProblem {
  std::string pointer;  // "/nodes/3/params/num_disparities"; "" for the whole file
  std::string node;     // the node's id, "" when not about one node
  int line = 0, col = 0;  // 1-based; 0 when the problem is in a --set, not the file
  std::string message;  // the loader's message without its location
};

// All problems of one graph file, each formatted with its location (messages()) and as
// the structure the editor shows on nodes and fields (problems(), in the same order).
class GraphError : public Error {
 public:
  explicit GraphError(std::vector<std::string> messages, std::vector<GraphProblem> problems = {});
  const std::vector<std::string>& messages() const { return messages_; }
  const std::vector<GraphProblem>& problems() const { return problems_; }

 private:
  std::vector<std::string> messages_;
  std::vector<GraphProblem> problems_;
};

// A text that parse_json refused (not JSON, a number beyond double range, nested too
// deep), located where it went wrong, with the pointer of the value being read.
struct JsonSyntaxError;
GraphError json_syntax_error(const JsonSyntaxError& e, std::string_view text, const std::string& file);

// Graph files used as nodes: a node `"type": "graph:parts/hand.json"` (the path relative
// to the using file's folder) stands for the nodes of that file, as a node editor's group
// does (Blender's node groups, Houdini's digital assets with promoted parameters). The
// file declares what its node shows:
//   "inputs":  {"left": {"to": ["colour.image", "shadow.image"], "doc": "..."}},
//   "outputs": {"spheres": {"from": "sphere.spheres", "doc": "..."}},
//   "params":  {"h_min": {"to": ["colour.h_min"], "doc": "..."}}
// A declared param takes its kind, range and checks from the first inner param it sets,
// and its default from the inner file. The loader splices the inner nodes into the using
// graph as NODE/INNER (node 'hand' holds 'hand/colour', ...), all in the using node's
// partition. A problem inside the inner file is reported at the using node, followed by
// the inner file's own file:line:col, pointer and node.
inline constexpr const char* kGraphTypePrefix = "graph:";
inline bool is_graph_type(std::string_view type) { return type.starts_with(kGraphTypePrefix); }
inline constexpr int kMaxGraphNesting = 8;     // graph files inside graph files
inline constexpr int kMaxGraphIncludes = 256;  // graph files one load reads in all

// Reads the file a "graph:FILE" node names; nothing when it cannot be read. The default
// reads the file system; the fuzz harness serves a fixed set from memory.
using GraphReader = std::function<std::optional<std::string>(const std::string& path)>;
std::optional<std::string> read_graph_file(const std::string& path);

// Overrides are "id.param=value": the value is parsed as JSON when it parses, else taken
// as a string; it goes through the same checks as the file's own params.
// On a node that uses a graph file, --set hand.h_min=2 sets the file's declared param, and
// --set cam.type=graph:FILE puts a graph file (FILE relative to the working directory) in
// any node's place, its params then checked against what that file declares.
Graph load_graph_file(const std::string& path, const Registry& registry,
                      const std::vector<std::string>& overrides = {}, const GraphReader& read = read_graph_file);
Graph load_graph_text(std::string_view text, const std::string& file, const Registry& registry,
                      const std::vector<std::string>& overrides = {}, const GraphReader& read = read_graph_file);

// The node a graph file makes for "type": "graph:FILE" (its declared inputs, outputs and
// params, as `graphrun describe` shows them); throws GraphError where the file does not
// load as such a node.
NodeSpec load_graph_part(const std::string& path, const Registry& registry, const GraphReader& read = read_graph_file);
// Whether a graph document declares inputs, outputs or params, i.e. is meant as a node.
bool is_graph_part(const json& document);

// A node's params checked against its spec and then its rules, defaults filled in; problems
// are appended to `problems` with pointers under `pointer`. InputPath values are resolved
// against `base_dir` (the graph file's folder), except the params named in `cwd_relative`
// (given on the command line, so relative to the working directory).
Params validate_params(const NodeSpec& spec, const json& given, const std::string& pointer,
                       std::vector<Diagnostic>& problems, const std::string& base_dir = "",
                       const std::set<std::string>& cwd_relative = {});

}  // namespace mxr
