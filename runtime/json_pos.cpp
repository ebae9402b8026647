#include "runtime/json_pos.hpp"

#include <cctype>

namespace mxr {

TextPos position_of(std::string_view text, std::size_t offset) {
  TextPos p;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++p.line;
      p.col = 1;
    } else {
      ++p.col;
    }
  }
  return p;
}

std::string pointer_token(std::string_view key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

namespace {

// Builds the value as nlohmann's own DOM parser does (a stack of the containers still
// open: each is the last element of the one below, so none moves while it is open), stops
// at kMaxJsonDepth, and keeps what the parser says about an error, where, and the JSON
// pointer of the value it was reading.
class DomBuilder {
 public:
  explicit DomBuilder(json& root) : root_(root) {}

  bool null() { return put(nullptr); }
  bool boolean(bool v) { return put(v); }
  bool number_integer(json::number_integer_t v) { return put(v); }
  bool number_unsigned(json::number_unsigned_t v) { return put(v); }
  bool number_float(json::number_float_t v, const json::string_t&) { return put(v); }
  bool string(json::string_t& v) { return put(std::move(v)); }
  bool binary(json::binary_t& v) { return put(json::binary(std::move(v))); }
  bool start_object(std::size_t) { return open(json::object()); }
  bool start_array(std::size_t) { return open(json::array()); }
  bool key(json::string_t& k) {
    key_ = std::move(k);
    key_pending_ = true;
    return true;
  }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool parse_error(std::size_t position, const std::string& token, const json::exception& e) {
    if (e.id == 406) {  // the number ends at `position`
      error_.offset = position >= token.size() ? position - token.size() : 0;
      std::string number = token.size() > 40 ? token.substr(0, 40) + "..." : token;
      error_.message = "number out of range: " + number + " (beyond double range)";
    } else {  // `position` counts the byte the parser stopped at
      error_.offset = position == 0 ? 0 : position - 1;
      std::string what = e.what();
      auto cut = what.find("] ");
      error_.message = cut == std::string::npos ? what : what.substr(cut + 2);
    }
    error_.pointer = reading();
    failed_ = true;
    return false;
  }

  bool too_deep() const { return too_deep_; }
  bool failed() const { return failed_; }
  const JsonSyntaxError& error() const { return error_; }

 private:
  // The pointer of the value the parser reads now: the next element of an open array,
  // the member of an open object whose key it has read, else that object.
  std::string reading() const {
    std::string pointer;
    for (const std::string& t : tokens_) pointer += "/" + t;
    if (open_.empty()) return pointer;
    if (open_.back()->is_array()) return pointer + "/" + std::to_string(open_.back()->size());
    return key_pending_ ? pointer + "/" + pointer_token(key_) : pointer;
  }
  json* place(json v) {
    if (open_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    json& parent = *open_.back();
    if (parent.is_array()) {
      parent.push_back(std::move(v));
      return &parent.back();
    }
    key_pending_ = false;
    json& slot = parent[key_];
    slot = std::move(v);
    return &slot;
  }
  bool put(json v) {
    place(std::move(v));
    return true;
  }
  bool open(json container) {
    const std::string pointer = reading();
    if (open_.size() == static_cast<std::size_t>(kMaxJsonDepth)) {
      too_deep_ = true;
      error_.pointer = pointer;
      return false;
    }
    if (!open_.empty()) tokens_.push_back(pointer.substr(pointer.rfind('/') + 1));
    open_.push_back(place(std::move(container)));
    return true;
  }
  bool close() {
    open_.pop_back();
    if (!tokens_.empty()) tokens_.pop_back();
    return true;
  }

  json& root_;
  std::vector<json*> open_;
  std::vector<std::string> tokens_;  // the pointer tokens of open_, less the root
  std::string key_;
  bool key_pending_ = false, too_deep_ = false, failed_ = false;
  JsonSyntaxError error_;
};

// The byte that opens level kMaxJsonDepth + 1 of `text`.
std::size_t too_deep_at(std::string_view text) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return text.size();
}

}  // namespace

std::optional<json> parse_json(std::string_view text, JsonSyntaxError& error) {
  json value;
  DomBuilder builder(value);
  if (json::sax_parse(text.begin(), text.end(), &builder, json::input_format_t::json, true))
    return value;
  error = builder.error();
  if (builder.too_deep()) {
    error.offset = too_deep_at(text);
    error.message = "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels";
  } else if (!builder.failed()) {
    error = {0, "", "not JSON"};
  }
  return std::nullopt;
}

std::string show_json(const json& value, std::size_t max) {
  std::string s = value.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() <= max) return s;
  std::size_t cut = max;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 sequence
  return s.substr(0, cut) + "...";
}

std::optional<int> json_int(const json& v, int lo, int hi) {
  if (!v.is_number_integer()) return std::nullopt;
  if (v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)) return std::nullopt;
  const auto n = v.get<std::int64_t>();
  if (n < lo || n > hi) return std::nullopt;
  return static_cast<int>(n);
}

namespace {

// A scanner over valid JSON that records where each value (and each member's key) starts.
class Scanner {
 public:
  Scanner(std::string_view text, std::map<std::string, TextPos>& values,
          std::map<std::string, TextPos>& keys, std::vector<JsonPositions::Duplicate>& duplicates)
      : text_(text), values_(values), keys_(keys), duplicates_(duplicates) {}

  void value(const std::string& pointer) {
    skip_space();
    values_[pointer] = pos_;
    char c = peek();
    if (c == '{') {
      advance();
      skip_space();
      if (peek() == '}') return advance();
      std::map<std::string, TextPos> seen;  // this object's keys
      while (true) {
        skip_space();
        TextPos key_pos = pos_;
        std::string key = string();
        std::string child = pointer + "/" + pointer_token(key);
        if (auto [it, fresh] = seen.emplace(key, key_pos); !fresh)
          duplicates_.push_back({child, it->second, key_pos});
        keys_[child] = key_pos;
        skip_space();
        advance();  // ':'
        value(child);
        skip_space();
        if (peek() == ',') {
          advance();
          continue;
        }
        return advance();  // '}'
      }
    }
    if (c == '[') {
      advance();
      skip_space();
      if (peek() == ']') return advance();
      for (int i = 0;; ++i) {
        value(pointer + "/" + std::to_string(i));
        skip_space();
        if (peek() == ',') {
          advance();
          continue;
        }
        return advance();  // ']'
      }
    }
    if (c == '"') {
      string();
      return;
    }
    // number, true, false, null
    while (i_ < text_.size() && !std::isspace(static_cast<unsigned char>(peek())) && peek() != ',' &&
           peek() != '}' && peek() != ']')
      advance();
  }

 private:
  char peek() const { return i_ < text_.size() ? text_[i_] : '\0'; }
  void advance() {
    if (i_ >= text_.size()) return;
    if (text_[i_] == '\n') {
      ++pos_.line;
      pos_.col = 1;
    } else {
      ++pos_.col;
    }
    ++i_;
  }
  void skip_space() {
    while (i_ < text_.size() && std::isspace(static_cast<unsigned char>(peek()))) advance();
  }
  // The string's value, escapes decoded as the parser decodes them, so that pointers made
  // from keys name the parsed members.
  std::string string() {
    std::string out;
    advance();  // opening quote
    while (i_ < text_.size() && peek() != '"') {
      if (peek() != '\\') {
        out += peek();
        advance();
        continue;
      }
      advance();
      const char e = peek();
      advance();
      switch (e) {
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': append_utf8(out, code_point()); break;
        default: out += e;  // " \ /
      }
    }
    advance();  // closing quote
    return out;
  }
  unsigned hex4() {
    unsigned v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = peek();
      advance();
      v = v * 16 + static_cast<unsigned>(std::isdigit(static_cast<unsigned char>(c)) ? c - '0' : (c | 0x20) - 'a' + 10);
    }
    return v;
  }
  // After "\u": one code point, joining a surrogate pair (valid JSON has only whole pairs).
  unsigned code_point() {
    unsigned v = hex4();
    if (v >= 0xD800 && v < 0xDC00) {
      advance();  // '\\'
      advance();  // 'u'
      v = 0x10000 + ((v - 0xD800) << 10) + (hex4() - 0xDC00);
    }
    return v;
  }
  static void append_utf8(std::string& out, unsigned c) {
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else if (c < 0x800) {
      out += static_cast<char>(0xC0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3F));
    } else if (c < 0x10000) {
      out += static_cast<char>(0xE0 | (c >> 12));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (c & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (c >> 18));
      out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (c & 0x3F));
    }
  }

  std::string_view text_;
  std::map<std::string, TextPos>& values_;
  std::map<std::string, TextPos>& keys_;
  std::vector<JsonPositions::Duplicate>& duplicates_;
  std::size_t i_ = 0;
  TextPos pos_;
};

TextPos nearest(const std::map<std::string, TextPos>& m, std::string pointer) {
  while (true) {
    if (auto it = m.find(pointer); it != m.end()) return it->second;
    if (pointer.empty()) return {};
    pointer.erase(pointer.rfind('/'));
  }
}

}  // namespace

JsonPositions::JsonPositions(std::string_view text) {
  Scanner(text, values_, keys_, duplicates_).value("");
}

TextPos JsonPositions::at(const std::string& pointer) const { return nearest(values_, pointer); }

TextPos JsonPositions::key_at(const std::string& pointer) const {
  if (auto it = keys_.find(pointer); it != keys_.end()) return it->second;
  return at(pointer);
}

}  // namespace mxr
