// The message of what `f` throws, or "" when it throws nothing: for tests that check where
// and what an error says, not only that one is thrown.
#pragma once

#include <exception>
#include <functional>
#include <string>

namespace mxr::testing {

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace mxr::testing
