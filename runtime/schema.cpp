#include "runtime/schema.hpp"

#include "runtime/graph.hpp"

namespace mxr {

json params_schema(const NodeSpec& spec) {
  json props = json::object(), required = json::array();
  for (const ParamSpec& p : spec.params) {
    props[p.name] = p.schema();
    if (p.required()) required.push_back(p.name);
  }
  json s = {{"type", "object"}, {"properties", props}, {"additionalProperties", false}};
  if (!required.empty()) s["required"] = required;
  return s;
}

namespace {

// "inputs" / "outputs" / "params" of a graph file used as a node: name -> {to|from, doc}.
json declared(const char* key, const char* what) {
  json names = {{"type", "string"}, {"pattern", "^[A-Za-z0-9_-]+\\.[A-Za-z0-9_]+$"}};
  json to = std::string(key) == "from" ? names : json{{"oneOf", {names, {{"type", "array"}, {"items", names}, {"minItems", 1}}}}};
  json entry = {{"type", "object"}, {"required", {key}}, {"additionalProperties", false}};
  entry["properties"] = {{key, to}, {"doc", {{"type", "string"}}}};
  return {{"type", "object"}, {"description", what}, {"additionalProperties", entry}};
}

}  // namespace

json graph_schema(const Registry* registry) {
  json endpoint = {{"type", "string"}, {"pattern", "^[A-Za-z0-9_-]+\\.[A-Za-z0-9_]+$"}, {"description", "node.port"}};
  json node = {
      {"type", "object"},
      {"required", {"id", "type"}},
      {"additionalProperties", false},
      {"properties",
       {{"id", {{"type", "string"}, {"pattern", "^[A-Za-z0-9_-]+$"}}},
        {"type", {{"type", "string"}, {"description", "node type, area.name (graphrun nodes), or graph:FILE (a graph file used as a node)"}}},
        {"partition", {{"type", "string"}}},
        {"params", {{"type", "object"}, {"description", "by name; unknown names are errors"}}},
        {"on_error", {{"enum", {"stop", "skip"}}, {"default", "stop"}}},
        {"ui", {{"type", "object"}, {"description", "node-editor data (position, ...); kept, not read"}}},
        {"doc", {{"type", "string"}}}}}};
  json schema = {
      {"$schema", "https://json-schema.org/draft/2020-12/schema"},
      {"$id", "https://mxr.invalid/schemas/graph.schema.json"},
      {"title", "mxr graph file"},
      {"type", "object"},
      {"required", {"format", "version", "nodes"}},
      {"additionalProperties", false},
      {"properties",
       {{"$schema", {{"type", "string"}}},
        {"format", {{"const", "mxr.graph"}}},
        {"version", {{"const", 1}}},
        {"name", {{"type", "string"}}},
        {"doc", {{"type", "string"}}},
        {"inputs", declared("to", "an input of this graph used as a node: the inner inputs it feeds")},
        {"outputs", declared("from", "an output of this graph used as a node: the inner output it shows")},
        {"params", declared("to", "a param of this graph used as a node: the inner params it sets")},
        {"partitions",
         {{"type", "object"},
          {"additionalProperties",
           {{"type", "object"},
            {"additionalProperties", false},
            {"properties",
             {{"threads", {{"type", "integer"}, {"minimum", 1}, {"description", "pool size; default one per core"}}},
              {"main_thread", {{"type", "boolean"}, {"description", "run on the process's main thread (GLFW)"}}},
              {"doc", {{"type", "string"}}}}}}}}},
        {"nodes", {{"type", "array"}, {"items", {{"$ref", "#/$defs/node"}}}}},
        {"edges",
         {{"type", "array"},
          {"items",
           {{"type", "object"},
            {"required", {"from", "to"}},
            {"additionalProperties", false},
            {"properties",
             {{"from", endpoint},
              {"to", endpoint},
              {"queue",
               {{"type", "object"},
                {"additionalProperties", false},
                {"properties",
                 {{"capacity", {{"type", "integer"}, {"minimum", 1}, {"default", kDefaultQueueCapacity}}},
                  {"policy", {{"enum", {"block", "drop_oldest", "latest"}}, {"default", "block"}}}}}}},
              {"ui", {{"type", "object"}}},
              {"doc", {{"type", "string"}}}}}}}}},
        {"ui", {{"type", "object"}, {"description", "groups, comments: kept, not read"}}}}},
      {"$defs", {{"node", node}}}};
  if (registry) {
    json cases = json::array();
    for (const NodeType* t : registry->all()) {
      schema["$defs"]["params." + t->spec.type] = params_schema(t->spec);
      cases.push_back({{"if", {{"properties", {{"type", {{"const", t->spec.type}}}}}}},
                       {"then", {{"properties", {{"params", {{"$ref", "#/$defs/params." + t->spec.type}}}}}}}});
    }
    schema["$defs"]["node"]["allOf"] = cases;
  }
  return schema;
}

}  // namespace mxr
