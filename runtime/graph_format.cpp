#include "runtime/graph_format.hpp"

#include <charconv>
#include <cmath>

#include "runtime/graph.hpp"
#include "runtime/json_pos.hpp"

namespace mxr {

namespace {

// ECMA-262 Number::toString(x) from the shortest round-trip digits d1..dk and the
// exponent n, where x = 0.d1..dk * 10^n.
std::string ecmascript_number(double x) {
  if (x == 0) return "0";  // -0 too, as JavaScript writes it
  std::string sign = x < 0 ? "-" : "";
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, std::fabs(x), std::chars_format::scientific);
  (void)ec;  // 64 bytes always hold a double
  std::string sci(buf, end);  // "d.ddde+XX"
  auto e = sci.find('e');
  std::string digits = sci.substr(0, e);
  if (digits.size() > 1) digits.erase(1, 1);  // drop the '.'
  int k = static_cast<int>(digits.size());
  int n = std::stoi(sci.substr(e + 1)) + 1;
  if (k <= n && n <= 21) return sign + digits + std::string(n - k, '0');
  if (0 < n && n <= 21) return sign + digits.substr(0, n) + "." + digits.substr(n);
  if (-6 < n && n <= 0) return sign + "0." + std::string(-n, '0') + digits;
  std::string exp = (n - 1 < 0 ? "-" : "+") + std::to_string(std::abs(n - 1));
  return sign + digits.substr(0, 1) + (k > 1 ? "." + digits.substr(1) : "") + "e" + exp;
}

// nlohmann escapes exactly as JSON.stringify does: \" \\ \b \f \n \r \t, other control
// characters as \u00xx, everything else (UTF-8 included) as it is.
std::string quoted(const std::string& s) { return json(s).dump(-1, ' ', false); }

std::string flat(const json& v) {
  if (v.is_object()) {
    std::string out = "{";
    for (const auto& [key, member] : v.items())
      out += (out.size() > 1 ? ", " : "") + quoted(key) + ": " + flat(member);
    return out + "}";
  }
  if (v.is_array()) {
    std::string out = "[";
    for (const auto& element : v) out += (out.size() > 1 ? ", " : "") + flat(element);
    return out + "]";
  }
  if (v.is_number()) return format_number(v);
  return v.dump(-1, ' ', false);
}

// Writes `v`, which starts `column` columns into a line indented by `indent` and is
// followed by `after` more characters (a comma) on that line.
void write(std::string& out, const json& v, int indent, int column, int after) {
  std::string one_line = flat(v);
  bool is_container = v.is_object() || v.is_array();
  if (!is_container || v.empty() || column + static_cast<int>(one_line.size()) + after <= kGraphLineWidth) {
    out += one_line;
    return;
  }
  std::string pad(indent + 2, ' ');
  out += v.is_object() ? "{\n" : "[\n";
  std::size_t i = 0, last = v.size() - 1;
  for (auto it = v.begin(); it != v.end(); ++it, ++i) {
    out += pad;
    int col = indent + 2;
    if (v.is_object()) {
      std::string key = quoted(it.key()) + ": ";
      out += key;
      col += static_cast<int>(key.size());
    }
    write(out, *it, indent + 2, col, i == last ? 0 : 1);
    out += i == last ? "\n" : ",\n";
  }
  out += std::string(indent, ' ') + (v.is_object() ? "}" : "]");
}

}  // namespace

std::string format_number(const json& number) {
  if (number.is_number_float()) {
    double x = number.get<double>();
    return std::isfinite(x) ? ecmascript_number(x) : "null";
  }
  return number.dump();
}

std::string format_graph(const json& document) {
  std::string out;
  write(out, document, 0, 0, 0);
  return out + "\n";
}

std::string format_graph_text(std::string_view text, const std::string& file) {
  JsonSyntaxError error;
  const std::optional<json> document = parse_json(text, error);
  if (!document) throw json_syntax_error(error, text, file);
  return format_graph(*document);
}

}  // namespace mxr
