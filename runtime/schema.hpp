// JSON Schema (draft 2020-12) of the graph file format. The base schema is what
// schemas/graph.schema.json holds; with a registry, each node type's params get their own
// schema, generated from its spec.
#pragma once

#include "runtime/registry.hpp"

namespace mxr {

json graph_schema(const Registry* registry = nullptr);
json params_schema(const NodeSpec& spec);

}  // namespace mxr
