// JSON as the loader meets it from users: parsing that says where every problem is, where
// each value of a parsed text starts (by JSON pointer, so that a problem found in the value
// is reported as file:line:col; nlohmann::json keeps no positions), and values shown and
// read without the library's own exceptions.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/port_types.hpp"

namespace mxr {

// The deepest nesting a parsed text may have: nlohmann's dump, copy and comparison recurse
// once per level, so a text nested a million deep would overflow the stack after parsing.
inline constexpr int kMaxJsonDepth = 100;

struct JsonSyntaxError {
  std::size_t offset = 0;  // the byte the problem is at
  std::string pointer;     // of the value being read there ("" for the whole text)
  std::string message;     // "syntax error while parsing value - unexpected ','; ..."
};

// Strict JSON (RFC 8259, as nlohmann::json::parse reads it), or nothing and `error` where
// the text is not JSON, holds a number beyond double range, or nests deeper than
// kMaxJsonDepth. Never throws for any input.
std::optional<json> parse_json(std::string_view text, JsonSyntaxError& error);

// A JSON value in a message: compact, invalid UTF-8 replaced, cut to about `max` bytes.
std::string show_json(const json& value, std::size_t max = 80);

// `v` as an int when it is a JSON integer in [lo, hi] (0 <= hi); get<int>() would wrap
// 4294967297 to 1.
std::optional<int> json_int(const json& v, int lo, int hi);

struct TextPos {
  int line = 1, col = 1;
};

// Line and column (1-based, columns in bytes) of byte `offset` in `text`.
TextPos position_of(std::string_view text, std::size_t offset);

// Escapes one reference token of a JSON pointer (RFC 6901: ~ -> ~0, / -> ~1).
std::string pointer_token(std::string_view key);

class JsonPositions {
 public:
  // `text` must be valid JSON (parse it with parse_json first).
  explicit JsonPositions(std::string_view text);
  // Position of the value at `pointer`, or of its nearest ancestor that exists.
  TextPos at(const std::string& pointer) const;
  // Position of the key of the member at `pointer` (for "unknown key" errors).
  TextPos key_at(const std::string& pointer) const;

  // A key written twice in one object: JSON allows it, but the parsed value keeps only the
  // last, so a graph file that repeats a key loses what it said first.
  struct Duplicate {
    std::string pointer;  // of the member
    TextPos first, again;  // where its key is written
  };
  const std::vector<Duplicate>& duplicates() const { return duplicates_; }

 private:
  std::map<std::string, TextPos> values_, keys_;
  std::vector<Duplicate> duplicates_;
};

}  // namespace mxr
