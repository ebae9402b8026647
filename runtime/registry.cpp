#include "runtime/registry.hpp"

#include <algorithm>
#include <cstdint>

namespace mxr {

Registry::Registry() {
  port_types_.add<std::int64_t>("int", "a 64-bit integer", [](const std::int64_t& v) { return json(v); });
  port_types_.add<double>("scalar", "a double", [](const double& v) { return json(v); });
}

void Registry::add_erased(NodeType type) {
  const NodeSpec& s = type.spec;
  auto fail = [&](const std::string& what) { throw Error("node type '" + s.type + "': " + what); };
  if (s.type.find('.') == std::string::npos) fail("type names are 'area.name'");
  if (auto it = nodes_.find(s.type); it != nodes_.end())
    fail("registered twice: by " + describe_origin(it->second.origin) + " and by " + describe_origin(origin_));
  auto check_ports = [&](const std::vector<PortSpec>& ports, const char* dir) {
    for (const PortSpec& port : ports) {
      if (port.type == kAnyType) {
        if (port.cpp_type != typeid(Packet))
          fail(std::string(dir) + " '" + port.name + "' is 'any' but its handle is not In/Out<Packet>");
        continue;
      }
      const PortType* t = port_types_.find(port.type);
      if (!t) fail(std::string(dir) + " '" + port.name + "' has unknown port type '" + port.type + "'");
      // An Out<Packet> typed by a param (source.push) emits packets of whichever type it names.
      bool typed_packets = port.cpp_type == typeid(Packet) && !port.type_param.empty();
      if (!typed_packets && t->cpp_type != port.cpp_type)
        fail(std::string(dir) + " '" + port.name + "': port type '" + port.type +
             "' carries another C++ type than the port's handle");
    }
  };
  for (const PortSpec& out : s.outputs)
    for (const auto& [value, t] : out.type_by_value)
      if (!port_types_.find(t) || (out.cpp_type != typeid(Packet) && port_types_.find(t)->cpp_type != out.cpp_type))
        fail("output '" + out.name + "': " + out.type_param + " = " + value + " names port type '" + t +
             "', unknown or of another C++ type");
  check_ports(s.inputs, "input");
  check_ports(s.outputs, "output");
  for (std::size_t i = 0; i < s.params.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (s.params[i].name == s.params[j].name) fail("param '" + s.params[i].name + "' is declared twice");
  for (const ParamRule& r : s.rules)
    if (!r.param.empty() && !s.find_param(r.param)) fail("a rule names param '" + r.param + "', which the spec does not declare");
  for (const ParamSpec& p : s.params) {
    if (p.kind == ParamKind::Enum && p.choices.empty()) fail("param '" + p.name + "' is an enum with no choices");
    if (!p.required())
      if (std::string err = p.validate(p.default_value); !err.empty())
        fail("default of param '" + p.name + "' " + err);
  }
  type.origin = origin_;
  std::string name = s.type;
  nodes_.emplace(std::move(name), std::move(type));
}

void Registry::check_param_handles(const NodeSpec& s, const std::vector<const ParamHandleBase*>& declared) {
  auto fail = [&](const std::string& what) { throw Error("node type '" + s.type + "': " + what); };
  for (const ParamSpec& p : s.params) {
    if (!p.handle) fail("param '" + p.name + "' has no typed handle (declare it as a Param<T> of the node class)");
    if (std::find(declared.begin(), declared.end(), p.handle) == declared.end())
      fail("param '" + p.name + "' is declared with a handle of another node class");
  }
  for (const ParamHandleBase* h : declared)
    if (std::none_of(s.params.begin(), s.params.end(), [&](const ParamSpec& p) { return p.handle == h; }))
      fail("param handle '" + h->name() + "' is not declared in the spec, so reading it would fail at run time");
}

void Registry::set_origin(std::string origin) {
  origin_ = origin;
  port_types_.set_origin(std::move(origin));
}

const NodeType* Registry::find(const std::string& type) const {
  auto it = nodes_.find(type);
  return it == nodes_.end() ? nullptr : &it->second;
}

std::vector<const NodeType*> Registry::all() const {
  std::vector<const NodeType*> out;
  for (const auto& [name, type] : nodes_) out.push_back(&type);
  return out;
}

}  // namespace mxr
