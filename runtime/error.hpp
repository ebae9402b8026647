// Errors that reach the user. A message says what is wrong; the runtime adds where
// (file:line:col, JSON pointer, node id and type, seq) as the error travels up.
#pragma once

#include <stdexcept>
#include <string>

namespace mxr {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One problem found while loading a graph: the JSON pointer it is about and a message.
struct Diagnostic {
  std::string pointer;  // "/nodes/3/params/num_disparities"
  std::string node_id;    // empty when not about one node
  std::string node_type;  // its type, when known
  std::string message;  // "must be a multiple of 16 (got 60)"
  bool at_key = false;  // located at the member's key (an unknown key), not its value
};

}  // namespace mxr
