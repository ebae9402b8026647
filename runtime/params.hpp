// Param specs and validated param values. A node's params are checked against its spec
// when the graph loads (type, range, enum, custom rule); open() reads them by name.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "runtime/port_types.hpp"

namespace mxr {

enum class ParamKind { Int, Float, Bool, String, Enum, IntArray, FloatArray, Json };
const char* to_string(ParamKind kind);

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

  bool required() const { return default_value.is_null(); }
  // "" when `value` is acceptable, else what is wrong with it.
  std::string validate(const json& value) const;
  json schema() const;  // JSON Schema of one value
};

// A node's params after validation: every spec'd param present (defaults filled in).
class Params {
 public:
  Params() = default;
  explicit Params(json values) : values_(std::move(values)) {}

  std::int64_t integer(const std::string& name) const;
  double number(const std::string& name) const;  // Float, or Int widened
  bool flag(const std::string& name) const;
  std::string str(const std::string& name) const;  // String or Enum
  std::vector<std::int64_t> integers(const std::string& name) const;
  std::vector<double> numbers(const std::string& name) const;
  const json& raw(const std::string& name) const;
  const json& all() const { return values_; }

 private:
  json values_ = json::object();
};

}  // namespace mxr
