#include "runtime/node.hpp"

namespace mxr {

NodeSpec& NodeSpec::add_input(int index, const char* name, std::string port_type,
                              std::string port_doc, bool required, Sync sync,
                              std::type_index cpp) {
  if (index != static_cast<int>(inputs.size()))
    throw Error(type + ": input '" + name + "' declared with index " + std::to_string(index) +
                " but is input #" + std::to_string(inputs.size()));
  inputs.push_back(PortSpec{name, std::move(port_type), std::move(port_doc), required, sync, cpp, "", {}});
  return *this;
}

NodeSpec& NodeSpec::add_output(int index, const char* name, std::string port_type,
                               std::string port_doc, std::type_index cpp) {
  if (index != static_cast<int>(outputs.size()))
    throw Error(type + ": output '" + name + "' declared with index " + std::to_string(index) +
                " but is output #" + std::to_string(outputs.size()));
  outputs.push_back(PortSpec{name, std::move(port_type), std::move(port_doc), true, Sync::Seq, cpp, "", {}});
  return *this;
}

NodeSpec& NodeSpec::param(std::string name, ParamKind kind, json default_value,
                          std::string param_doc) {
  ParamSpec p;
  p.name = std::move(name);
  p.kind = kind;
  p.default_value = std::move(default_value);
  p.doc = std::move(param_doc);
  params.push_back(std::move(p));
  return *this;
}

NodeSpec& NodeSpec::add_param(const ParamHandleBase& handle, json default_value, std::string param_doc) {
  param(handle.name(), handle.kind(), std::move(default_value), std::move(param_doc));
  params.back().handle = &handle;
  return *this;
}

NodeSpec& NodeSpec::rule(const ParamHandleBase& param, std::string what,
                         std::function<std::string(const Params&)> check) {
  rules.push_back({param.name(), std::move(what), std::move(check)});
  return *this;
}

NodeSpec& NodeSpec::rule(std::string what, std::function<std::string(const Params&)> check) {
  rules.push_back({"", std::move(what), std::move(check)});
  return *this;
}

NodeSpec& NodeSpec::type_output_by(const std::string& param_name,
                                   std::map<std::string, std::string> types) {
  const ParamSpec* p = find_param(param_name);
  if (!p || p->kind != ParamKind::Enum)
    throw Error(type + ": output '" + outputs.back().name + "' is typed by '" + param_name +
                "', which is not an enum param declared before it");
  PortSpec& out = outputs.back();
  out.type_param = param_name;
  out.type_by_value = std::move(types);
  for (const std::string& c : p->choices)
    if (!out.type_by_value.count(c))
      throw Error(type + ": output '" + out.name + "' has no port type for " + param_name + " = " + c);
  out.type = out.type_by_value.at(p->default_value.get<std::string>());
  return *this;
}

ParamSpec& NodeSpec::last_param() {
  if (params.empty()) throw Error(type + ": a param modifier comes before any param");
  return params.back();
}

NodeSpec& NodeSpec::range(std::optional<double> min, std::optional<double> max) {
  last_param().min = min;
  last_param().max = max;
  return *this;
}

NodeSpec& NodeSpec::choices(std::vector<std::string> values) {
  if (last_param().kind != ParamKind::String && last_param().kind != ParamKind::Enum)
    throw Error(type + ": param '" + last_param().name + "' has choices but is a " + to_string(last_param().kind));
  last_param().kind = ParamKind::Enum;
  last_param().choices = std::move(values);
  return *this;
}

NodeSpec& NodeSpec::unit(std::string unit_name) {
  last_param().unit = std::move(unit_name);
  return *this;
}

NodeSpec& NodeSpec::check(std::function<std::string(const json&)> rule) {
  last_param().check = std::move(rule);
  return *this;
}

namespace {
template <class T>
const T* find_named(const std::vector<T>& items, const std::string& name) {
  for (const T& item : items)
    if (item.name == name) return &item;
  return nullptr;
}
}  // namespace

const PortSpec* NodeSpec::find_input(const std::string& name) const { return find_named(inputs, name); }
const PortSpec* NodeSpec::find_output(const std::string& name) const { return find_named(outputs, name); }
const ParamSpec* NodeSpec::find_param(const std::string& name) const { return find_named(params, name); }

json NodeSpec::describe() const {
  json j = {{"type", type}, {"doc", doc}, {"inputs", json::array()}, {"outputs", json::array()},
            {"params", json::array()}};
  for (const auto& in : inputs)
    j["inputs"].push_back({{"name", in.name}, {"type", in.type}, {"required", in.required},
                           {"sync", in.sync == Sync::Seq ? "seq" : "latest"}, {"doc", in.doc}});
  for (const auto& out : outputs)
    j["outputs"].push_back({{"name", out.name},
                            {"type", out.type},
                            {"doc", out.doc},
                            {"type_param", out.type_param.empty() ? json() : json(out.type_param)}});
  for (const auto& p : params)
    j["params"].push_back({{"name", p.name},
                           {"type", to_string(p.kind)},
                           {"default", p.default_value},
                           {"min", p.min ? json(*p.min) : json()},
                           {"max", p.max ? json(*p.max) : json()},
                           {"enum", p.choices.empty() ? json() : json(p.choices)},
                           {"unit", p.unit},
                           {"doc", p.doc}});
  for (const auto& r : rules) j["rules"].push_back({{"param", r.param.empty() ? json() : json(r.param)}, {"doc", r.doc}});
  if (delay) j["delay"] = true;
  return j;
}

}  // namespace mxr
