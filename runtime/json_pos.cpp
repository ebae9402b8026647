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

// A scanner over valid JSON that records where each value (and each member's key) starts.
class Scanner {
 public:
  Scanner(std::string_view text, std::map<std::string, TextPos>& values,
          std::map<std::string, TextPos>& keys)
      : text_(text), values_(values), keys_(keys) {}

  void value(const std::string& pointer) {
    skip_space();
    values_[pointer] = pos_;
    char c = peek();
    if (c == '{') {
      advance();
      skip_space();
      if (peek() == '}') return advance();
      while (true) {
        skip_space();
        TextPos key_pos = pos_;
        std::string key = string();
        std::string child = pointer + "/" + pointer_token(key);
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
  // Raw key text; escapes other than \" and \\ are kept as written, which is enough to
  // name the keys of a graph file.
  std::string string() {
    std::string out;
    advance();  // opening quote
    while (i_ < text_.size() && peek() != '"') {
      if (peek() == '\\') {
        advance();
        if (peek() != '"' && peek() != '\\') out += '\\';
      }
      out += peek();
      advance();
    }
    advance();  // closing quote
    return out;
  }

  std::string_view text_;
  std::map<std::string, TextPos>& values_;
  std::map<std::string, TextPos>& keys_;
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

JsonPositions::JsonPositions(std::string_view text) { Scanner(text, values_, keys_).value(""); }

TextPos JsonPositions::at(const std::string& pointer) const { return nearest(values_, pointer); }

TextPos JsonPositions::key_at(const std::string& pointer) const {
  if (auto it = keys_.find(pointer); it != keys_.end()) return it->second;
  return at(pointer);
}

}  // namespace mxr
