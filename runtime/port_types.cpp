#include "runtime/port_types.hpp"

namespace mxr {

void PortTypeRegistry::add_erased(PortType type) {
  if (auto it = types_.find(type.name); it != types_.end())
    throw Error("port type '" + type.name + "' registered twice: by " + describe_origin(it->second.origin) +
                " and by " + describe_origin(origin_));
  type.origin = origin_;
  std::string name = type.name;
  types_.emplace(std::move(name), std::move(type));
}

const PortType* PortTypeRegistry::find(const std::string& name) const {
  auto it = types_.find(name);
  return it == types_.end() ? nullptr : &it->second;
}

std::vector<const PortType*> PortTypeRegistry::all() const {
  std::vector<const PortType*> out;
  for (const auto& [name, type] : types_) out.push_back(&type);
  return out;
}

bool PortTypeRegistry::compatible(const std::string& from, const std::string& to) const {
  if (from == kAnyType || to == kAnyType) return true;
  // Walk up the parents of `from`: a mask may go where an image.gray8 is expected.
  for (std::string t = from; !t.empty();) {
    if (t == to) return true;
    const PortType* type = find(t);
    t = type ? type->parent : "";
  }
  return false;
}

std::string describe_origin(const std::string& origin) {
  return origin.empty() ? "built in" : "plugin " + origin;
}

}  // namespace mxr
