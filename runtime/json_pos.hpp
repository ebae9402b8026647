// Where each value of a JSON text starts, by JSON pointer, so that a problem found in the
// parsed value can be reported as file:line:col. nlohmann::json keeps no positions.
#pragma once

#include <map>
#include <string>
#include <string_view>

namespace mxr {

struct TextPos {
  int line = 1, col = 1;
};

// Line and column (1-based, columns in bytes) of byte `offset` in `text`.
TextPos position_of(std::string_view text, std::size_t offset);

// Escapes one reference token of a JSON pointer (RFC 6901: ~ -> ~0, / -> ~1).
std::string pointer_token(std::string_view key);

class JsonPositions {
 public:
  // `text` must be valid JSON (parse it with nlohmann first).
  explicit JsonPositions(std::string_view text);
  // Position of the value at `pointer`, or of its nearest ancestor that exists.
  TextPos at(const std::string& pointer) const;
  // Position of the key of the member at `pointer` (for "unknown key" errors).
  TextPos key_at(const std::string& pointer) const;

 private:
  std::map<std::string, TextPos> values_, keys_;
};

}  // namespace mxr
