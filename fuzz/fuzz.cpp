#include "fuzz/fuzz.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace mxr::fuzz {

void fail(const char* file, int line, const std::string& what) {
  std::fprintf(stderr, "%s:%d: property failed: %s\n", file, line, what.c_str());
  std::abort();
}

InputFile::InputFile(const std::string& name)
    : path_((std::filesystem::temp_directory_path() /
             ("mxr_fuzz_" + std::to_string(getpid()) + "_" + name))
                .string()) {}

InputFile::~InputFile() {
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

const std::string& InputFile::write(const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path_, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  FUZZ_CHECK(out.good(), "cannot write " + path_);
  return path_;
}

bool located(const std::string& message, const std::string& file, std::string_view text) {
  if (message.compare(0, file.size() + 1, file + ":") != 0) return false;
  std::size_t i = file.size() + 1;
  auto number = [&](long& n) {
    const std::size_t start = i;
    n = 0;
    while (i < message.size() && message[i] >= '0' && message[i] <= '9' && i - start < 9)
      n = n * 10 + (message[i++] - '0');
    return i > start && i < message.size() && message[i++] == ':';
  };
  long line = 0, col = 0;
  if (!number(line) || !number(col) || message.compare(i, 2, " /") != 0) return false;
  // The place exists: line 1.. (lines + 1), column 1.. (its length + 1).
  long l = 1;
  std::size_t start = 0;
  for (std::size_t k = 0; k < text.size() && l < line; ++k)
    if (text[k] == '\n') ++l, start = k + 1;
  if (line < 1 || l != line || col < 1) return false;
  const std::size_t end = text.find('\n', start);
  const std::size_t length = (end == std::string_view::npos ? text.size() : end) - start;
  return static_cast<std::size_t>(col) <= length + 1;
}

std::string source_path(const std::string& relative) { return std::string(MXR_SOURCE_DIR) + "/" + relative; }

}  // namespace mxr::fuzz
