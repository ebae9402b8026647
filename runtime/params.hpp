// Params: typed handles declared once, their specs, and validated values.
//
// A node declares each param once, as a typed handle, and names it nowhere else:
//
//   class Morphology : public mxr::NodeBase<Morphology> {
//     enum class Shape { Rect, Ellipse, Cross };
//     static inline const Param<Shape> kShape{"shape", {{"rect", Shape::Rect}, {"ellipse", Shape::Ellipse},
//                                                       {"cross", Shape::Cross}}};
//     static inline const Param<int> kSize{"size"};
//     static mxr::NodeSpec spec() {
//       return mxr::NodeSpec("morph.open", "...")
//           .param(kShape, Shape::Rect, "structuring element shape")
//           .param(kSize, 3, "structuring element edge").range(1, 99).unit("px");
//     }
//     void open(const mxr::Params& p, mxr::OpenContext&) override { size_ = p.get(kSize); ... }
//   };
//
// The registry checks, when a node type is added, that every handle the class declares is
// declared in its spec and the spec has no param without a handle, so a read that the spec
// does not declare is an error before any graph loads. Rules across params are declared in
// the spec too (NodeSpec::rule) and run by the loader, so `graphrun validate` reports them.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "runtime/port_types.hpp"

namespace mxr {

enum class ParamKind { Int, Float, Bool, String, Enum, IntArray, FloatArray, Json, InputPath, OutputPath };
const char* to_string(ParamKind kind);

// Handle value types for file params. An input (a file or glob the node reads) given in a
// graph file is resolved against that file's folder; an output (a file the node writes) is
// left relative to the working directory, as gst-launch users expect. Both read as strings.
struct InputPath {};
struct OutputPath {};

// What a handle of type T reads as, and which kind of param it is.
template <class T, class = void>
struct ParamTraits;
template <class T>
struct ParamTraits<T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>>> {
  using value_type = T;
  static constexpr ParamKind kind = ParamKind::Int;
};
template <>
struct ParamTraits<double> {
  using value_type = double;
  static constexpr ParamKind kind = ParamKind::Float;
};
template <>
struct ParamTraits<bool> {
  using value_type = bool;
  static constexpr ParamKind kind = ParamKind::Bool;
};
template <>
struct ParamTraits<std::string> {
  using value_type = std::string;
  static constexpr ParamKind kind = ParamKind::String;  // Enum once .choices() is given
};
template <>
struct ParamTraits<InputPath> {
  using value_type = std::string;
  static constexpr ParamKind kind = ParamKind::InputPath;
};
template <>
struct ParamTraits<OutputPath> {
  using value_type = std::string;
  static constexpr ParamKind kind = ParamKind::OutputPath;
};
template <class T>
struct ParamTraits<std::vector<T>, std::enable_if_t<std::is_integral_v<T>>> {
  using value_type = std::vector<T>;
  static constexpr ParamKind kind = ParamKind::IntArray;
};
template <>
struct ParamTraits<std::vector<double>> {
  using value_type = std::vector<double>;
  static constexpr ParamKind kind = ParamKind::FloatArray;
};
template <>
struct ParamTraits<json> {
  using value_type = json;
  static constexpr ParamKind kind = ParamKind::Json;
};
template <class T>
struct ParamTraits<T, std::enable_if_t<std::is_enum_v<T>>> {
  using value_type = T;
  static constexpr ParamKind kind = ParamKind::Enum;
};

template <class T>
using ParamValue = typename ParamTraits<T>::value_type;

// The untyped part of a handle: its name and kind. A handle's identity is its address.
class ParamHandleBase {
 public:
  ParamHandleBase(const ParamHandleBase&) = delete;
  ParamHandleBase& operator=(const ParamHandleBase&) = delete;
  const std::string& name() const { return name_; }
  ParamKind kind() const { return kind_; }

 protected:
  ParamHandleBase(std::string name, ParamKind kind) : name_(std::move(name)), kind_(kind) {}
  ~ParamHandleBase() = default;

 private:
  std::string name_;
  ParamKind kind_;
};

// Every handle declared for node class N (as a static member of N, or of a param group
// instantiated for N), in declaration order; filled during static initialisation.
template <class N>
std::vector<const ParamHandleBase*>& declared_param_handles() {
  static std::vector<const ParamHandleBase*> handles;
  return handles;
}

// A typed handle of node class N. Declare it as `static inline const` (NodeBase<N>::Param).
template <class N, class T>
class ParamHandle : public ParamHandleBase {
 public:
  using value_type = ParamValue<T>;

  explicit ParamHandle(std::string name) requires(!std::is_enum_v<T>)
      : ParamHandleBase(std::move(name), ParamTraits<T>::kind) {
    declared_param_handles<N>().push_back(this);
  }
  // Enums: the names graph files use for each value.
  ParamHandle(std::string name, std::vector<std::pair<std::string, T>> names) requires std::is_enum_v<T>
      : ParamHandleBase(std::move(name), ParamKind::Enum), names_(std::move(names)) {
    declared_param_handles<N>().push_back(this);
  }

  // Enums: the name of a value and back (validated values always have one).
  const std::vector<std::pair<std::string, T>>& names() const requires std::is_enum_v<T> { return names_; }
  std::vector<std::string> choice_names() const requires std::is_enum_v<T> {
    std::vector<std::string> out;
    for (const auto& [n, v] : names_) out.push_back(n);
    return out;
  }
  std::string name_of(T value) const requires std::is_enum_v<T> {
    for (const auto& [n, v] : names_)
      if (v == value) return n;
    return {};
  }
  T value_of(const std::string& n) const requires std::is_enum_v<T> {
    for (const auto& [name, v] : names_)
      if (name == n) return v;
    throw Error("param '" + name() + "': no value named '" + n + "'");
  }

 private:
  std::vector<std::pair<std::string, T>> names_;  // enums only
};

class Params;

struct ParamSpec {
  std::string name;
  ParamKind kind = ParamKind::Int;
  json default_value;  // null: the param is required
  std::optional<double> min, max;
  std::vector<std::string> choices;  // Enum
  std::string unit;
  std::string doc;
  // Extra rule on a value of the right kind: returns "" when fine, else the message,
  // e.g. "must be a multiple of 16 (got 60)".
  std::function<std::string(const json&)> check;
  const ParamHandleBase* handle = nullptr;  // null only for specs built at run time (bindings)

  bool required() const { return default_value.is_null(); }
  // "" when `value` is acceptable, else what is wrong with it.
  std::string validate(const json& value) const;
  json schema() const;  // JSON Schema of one value
};

// A rule across params, run by the loader once each param is valid on its own; it is
// reported at `param` (the one to change), or at the node's params when `param` is "".
struct ParamRule {
  std::string param;
  std::string doc;  // what the rule demands, for describe: "p2 > p1"
  std::function<std::string(const Params&)> check;  // "" when fine, else the message
};

// A node's params after validation: every spec'd param present (defaults filled in).
class Params {
 public:
  Params() = default;
  explicit Params(json values, std::string base_dir = "")
      : values_(std::move(values)), base_dir_(std::move(base_dir)) {}

  template <class N, class T>
  ParamValue<T> get(const ParamHandle<N, T>& h) const {
    const json& v = raw(h.name());
    if constexpr (std::is_enum_v<T>) return h.value_of(v.template get<std::string>());
    else if constexpr (std::is_same_v<T, json>) return v;
    else if constexpr (std::is_same_v<T, bool>) return v.template get<bool>();
    else if constexpr (std::is_integral_v<T>) return static_cast<T>(v.template get<double>());
    else if constexpr (std::is_same_v<T, double>) return v.template get<double>();
    else if constexpr (ParamTraits<T>::kind == ParamKind::IntArray) {
      ParamValue<T> out;
      for (const auto& x : v) out.push_back(static_cast<typename ParamValue<T>::value_type>(x.template get<double>()));
      return out;
    } else if constexpr (ParamTraits<T>::kind == ParamKind::FloatArray) {
      return v.template get<std::vector<double>>();
    } else {
      return v.template get<std::string>();
    }
  }

  // A path named inside a json param (a mesh in a scene list): resolved like InputPath
  // params, against the graph file's folder.
  std::string input_path(const std::string& path) const;
  const std::string& base_dir() const { return base_dir_; }

  // Untyped access, for bindings whose specs are built at run time and for the loader.
  const json& raw(const std::string& name) const;
  const json& all() const { return values_; }

 private:
  json values_ = json::object();
  std::string base_dir_;
};

// A rule's check that `lo` <= `hi`; the message is about `hi`, where the rule reports it.
template <class N, class T>
std::string ordered(const Params& p, const ParamHandle<N, T>& lo, const ParamHandle<N, T>& hi) {
  if (p.get(lo) <= p.get(hi)) return "";
  return "must be >= " + lo.name() + " (got " + json(p.get(hi)).dump() + ", " + lo.name() + " is " +
         json(p.get(lo)).dump() + ")";
}

// `path` relative to `base_dir` (the folder of the graph file that named it); absolute
// paths, empty ones and a base of "" are left as they are.
std::string resolve_input_path(const std::string& path, const std::string& base_dir);

}  // namespace mxr
