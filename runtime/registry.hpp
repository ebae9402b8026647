// The registry: port types and node types known to a program. Registration is explicit
// (nodes/register_all.cpp lists every area, a plugin its own; runtime/plugin.hpp), so
// nothing disappears at link time.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/node.hpp"
#include "runtime/port_types.hpp"

namespace mxr {

struct NodeType {
  NodeSpec spec;
  std::function<std::unique_ptr<Node>()> make;
  std::string origin{};  // "" for mxr's own, else the plugin file that registered it
};

class Registry {
 public:
  Registry();  // knows the runtime's own types: any, int, scalar

  PortTypeRegistry& port_types() { return port_types_; }
  const PortTypeRegistry& port_types() const { return port_types_; }

  // Also checks that the class's param handles and its spec's params are the same set, so
  // that open() cannot read a param the spec does not declare.
  template <class N>
  void add() {
    NodeType type{N::spec(), [] { return std::unique_ptr<Node>(new N()); }};
    check_param_handles(type.spec, declared_param_handles<N>());
    add_erased(std::move(type));
  }
  // Checks the spec (port types exist and match the C++ types, indices are in order,
  // defaults satisfy their own rules); throws mxr::Error naming the node type if not.
  void add_erased(NodeType type);

  // Where the types added from now on come from: "" for mxr's own, else a plugin file.
  // A second registration of a type names both origins.
  void set_origin(std::string origin);
  const std::string& origin() const { return origin_; }

  const NodeType* find(const std::string& type) const;
  std::vector<const NodeType*> all() const;  // sorted by type name

 private:
  static void check_param_handles(const NodeSpec& spec, const std::vector<const ParamHandleBase*>& declared);

  PortTypeRegistry port_types_;
  std::map<std::string, NodeType> nodes_;
  std::string origin_;
};

}  // namespace mxr
