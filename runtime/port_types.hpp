// Named port types. Each name maps to one C++ value type and knows how to show a value
// as JSON (sink.jsonl). A type may name a parent it can stand in for (a `mask` is an
// `image.gray8`); `any` is fixed by what it connects to.
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <typeindex>
#include <vector>

#include "runtime/packet.hpp"

namespace mxr {

using json = nlohmann::ordered_json;

inline constexpr const char* kAnyType = "any";

struct PortType {
  std::string name;
  std::string doc;
  std::type_index cpp_type;
  std::string parent;  // "" or the name of a type this one can stand in for
  std::function<json(const Packet&)> to_json;
  std::string origin{};  // "" for mxr's own, else the plugin file that registered it
};

class PortTypeRegistry {
 public:
  template <class T>
  void add(std::string name, std::string doc, std::function<json(const T&)> to_json,
           std::string parent = "") {
    add_erased(PortType{std::move(name), std::move(doc), typeid(T), std::move(parent),
                        [f = std::move(to_json)](const Packet& p) { return f(p.get<T>()); }});
  }
  void add_erased(PortType type);
  void set_origin(std::string origin) { origin_ = std::move(origin); }  // see Registry

  const PortType* find(const std::string& name) const;
  std::vector<const PortType*> all() const;

  // True when a value of type `from` may flow into a port accepting `to`.
  bool compatible(const std::string& from, const std::string& to) const;

 private:
  std::map<std::string, PortType> types_;
  std::string origin_;
};

// "built in" for "", else "plugin FILE": where a port or node type comes from, for
// messages and `graphrun nodes`.
std::string describe_origin(const std::string& origin);

}  // namespace mxr
