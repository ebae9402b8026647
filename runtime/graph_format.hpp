// The canonical layout of a graph file. `graphrun fmt` writes it, `graphrun serve` saves
// in it, and every file in graphs/ is in it, so a graph opened in the editor and saved
// unchanged keeps its bytes, and a diff shows only what changed.
//
//  - Nothing is reordered, added or dropped: only whitespace and the spelling of numbers
//    change.
//  - An object or array is written on one line when that line fits in 100 columns
//    (indent, key and the comma after it included); otherwise one member per line,
//    indented by two spaces. A string longer than the line is never broken.
//  - Separators are ", " and ": " on a line; `{}` and `[]` when empty.
//  - Numbers are spelled as JavaScript spells them (ECMA-262 Number::toString, as in
//    RFC 8785): 1.0 -> 1, 0.40 -> 0.4, 1e-7 -> 1e-7. A browser reads a number and writes
//    it back the same, and the loader already takes 3.0 for the integer 3.
//  - Strings are escaped as JSON.stringify escapes them; the file ends with a newline.
#pragma once

#include <string>
#include <string_view>

#include "runtime/port_types.hpp"

namespace mxr {

inline constexpr int kGraphLineWidth = 100;

std::string format_graph(const json& document);

// Parses `text` (a JSON file named `file`, for messages) and formats it; a text that is
// not JSON throws GraphError with file:line:col.
std::string format_graph_text(std::string_view text, const std::string& file);

// The spelling of one number in the canonical layout.
std::string format_number(const json& number);

}  // namespace mxr
