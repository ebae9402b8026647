#include "runtime/params.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "runtime/json_pos.hpp"

namespace mxr {

const char* to_string(ParamKind kind) {
  switch (kind) {
    case ParamKind::Int: return "int";
    case ParamKind::Float: return "float";
    case ParamKind::Bool: return "bool";
    case ParamKind::String: return "string";
    case ParamKind::Enum: return "enum";
    case ParamKind::IntArray: return "int[]";
    case ParamKind::FloatArray: return "float[]";
    case ParamKind::Json: return "json";
    case ParamKind::InputPath: return "input path";
    case ParamKind::OutputPath: return "output path";
  }
  return "?";
}

namespace {

std::string kind_of(const json& v) {
  if (v.is_number_integer()) return "integer " + show_json(v);
  if (v.is_number()) return "number " + show_json(v);
  if (v.is_boolean()) return "boolean " + show_json(v);
  if (v.is_string()) return "string " + show_json(v);
  if (v.is_array()) return "array";
  if (v.is_object()) return "object";
  return "null";
}

// Integers may be written as 3.0; 3.5 is not an integer. Params read integers through a
// double, so only those a double holds exactly (|n| <= 2^53) are integers here.
constexpr double kExact = 9007199254740992.0;  // 2^53

bool is_integer(const json& v) {
  if (!v.is_number()) return false;
  const double x = v.get<double>();
  return std::abs(x) <= kExact && (v.is_number_integer() || x == std::floor(x));
}

std::string expected_integer(const json& v) {
  const bool huge = v.is_number() && std::abs(v.get<double>()) > kExact;
  return std::string(huge ? "expected an integer in [-2^53, 2^53]" : "expected an integer") + ", got " + kind_of(v);
}

std::string format_number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

}  // namespace

std::string ParamSpec::validate(const json& v) const {
  auto in_range = [&](double x) -> std::string {
    if ((min && x < *min) || (max && x > *max)) {
      std::string lo = min ? format_number(*min) : "-inf", hi = max ? format_number(*max) : "inf";
      return "must be in [" + lo + ", " + hi + "] (got " + format_number(x) + ")";
    }
    return "";
  };
  std::string err;
  switch (kind) {
    case ParamKind::Int:
      if (!is_integer(v)) return expected_integer(v);
      err = in_range(v.get<double>());
      break;
    case ParamKind::Float:
      if (!v.is_number()) return "expected a number, got " + kind_of(v);
      err = in_range(v.get<double>());
      break;
    case ParamKind::Bool:
      if (!v.is_boolean()) return "expected a boolean, got " + kind_of(v);
      break;
    case ParamKind::String:
    case ParamKind::InputPath:
    case ParamKind::OutputPath:
      if (!v.is_string()) return "expected a string, got " + kind_of(v);
      break;
    case ParamKind::Enum: {
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
      if (!v.is_string()) return "expected one of [" + list + "], got " + kind_of(v);
      bool found = false;
      for (const auto& c : choices) found = found || v.get<std::string>() == c;
      if (!found) return "expected one of [" + list + "], got " + show_json(v);
      break;
    }
    case ParamKind::IntArray:
    case ParamKind::FloatArray: {
      bool ints = kind == ParamKind::IntArray;
      if (!v.is_array()) return std::string("expected an array of ") + (ints ? "integers" : "numbers") + ", got " + kind_of(v);
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (ints && !is_integer(v[i])) return "element " + std::to_string(i) + ": " + expected_integer(v[i]);
        if (!ints && !v[i].is_number()) return "element " + std::to_string(i) + ": expected a number, got " + kind_of(v[i]);
        if (std::string e = in_range(v[i].get<double>()); !e.empty())
          return "element " + std::to_string(i) + ": " + e;
      }
      break;
    }
    case ParamKind::Json:
      break;
  }
  if (err.empty() && check) err = check(v);
  return err;
}

json ParamSpec::schema() const {
  json s = json::object();
  auto bounds = [&](json& t) {
    if (min) t["minimum"] = *min;
    if (max) t["maximum"] = *max;
  };
  switch (kind) {
    case ParamKind::Int: s["type"] = "integer"; bounds(s); break;
    case ParamKind::Float: s["type"] = "number"; bounds(s); break;
    case ParamKind::Bool: s["type"] = "boolean"; break;
    case ParamKind::String: s["type"] = "string"; break;
    case ParamKind::InputPath:
    case ParamKind::OutputPath:
      s["type"] = "string";
      s["format"] = kind == ParamKind::InputPath ? "input-path" : "output-path";
      break;
    case ParamKind::Enum: s["enum"] = choices; break;
    case ParamKind::IntArray:
    case ParamKind::FloatArray:
      s["type"] = "array";
      s["items"] = {{"type", kind == ParamKind::IntArray ? "integer" : "number"}};
      bounds(s["items"]);
      break;
    case ParamKind::Json: break;
  }
  s["description"] = doc + (unit.empty() ? "" : " [" + unit + "]");
  if (!default_value.is_null()) s["default"] = default_value;
  return s;
}

const json& Params::raw(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw Error("no param '" + name + "'");
  return *it;
}

std::string Params::input_path(const std::string& path) const { return resolve_input_path(path, base_dir_); }

std::string resolve_input_path(const std::string& path, const std::string& base_dir) {
  if (path.empty() || base_dir.empty() || path.front() == '/') return path;
  return (std::filesystem::path(base_dir) / path).lexically_normal().string();
}

}  // namespace mxr
