// Shared by the libFuzzer harnesses in fuzz/. Each harness defines LLVMFuzzerTestOneInput
// and is built two ways: with clang's -fsanitize=fuzzer (scripts/fuzz.sh), and with
// replay.cpp's main for the normal suite, which feeds it the files of its regression
// corpus (fuzz/regressions/NAME: every input that once failed) with any compiler.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace mxr::fuzz {

// Prints where and what, then aborts: libFuzzer keeps the input as a crash, and the
// replay test fails.
[[noreturn]] void fail(const char* file, int line, const std::string& what);

// The input as a file, for readers that take a path: one per harness process, rewritten
// for every input, removed at exit.
class InputFile {
 public:
  explicit InputFile(const std::string& name);  // "rig.yml": the extension readers see
  ~InputFile();
  const std::string& write(const std::uint8_t* data, std::size_t size);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// True when `message` starts with "FILE:LINE:COL: /" and LINE:COL lies within `text`.
bool located(const std::string& message, const std::string& file, std::string_view text);

// The source tree (compiled in), for inputs a harness builds on (graphs/hand_ar.json).
std::string source_path(const std::string& relative);

}  // namespace mxr::fuzz

#define FUZZ_CHECK(condition, what)                                      \
  do {                                                                   \
    if (!(condition)) ::mxr::fuzz::fail(__FILE__, __LINE__, (what));     \
  } while (0)
