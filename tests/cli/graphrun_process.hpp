// graphrun as a child process, as the CLI tests run it: its exit status, stdout and stderr.
#pragma once

#include <errno.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace mxr::testing {

struct Result {
  int code = -1;
  std::string out, err;
};

// A folder of this process's own: ctest runs the cases of one test file in parallel processes.
inline std::filesystem::path scratch() {
  std::filesystem::path p = std::filesystem::temp_directory_path() /
                            ("mxr_" + std::string(program_invocation_short_name) + "_" + std::to_string(getpid()));
  std::filesystem::create_directories(p);
  return p;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// GRAPHRUN with `args`, in an environment without mxr's own variables unless `env`
// ("K=V" each) sets them, so what the caller's shell exports cannot change a result.
inline Result graphrun(const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
  const std::filesystem::path out = scratch() / "stdout", err = scratch() / "stderr";
  std::string cmd = "env -u MXR_PLUGIN_PATH -u MXR_LOG_LEVEL";
  for (const auto& e : env) cmd += " '" + e + "'";
  cmd += " " GRAPHRUN;
  for (const auto& a : args) cmd += " '" + a + "'";
  cmd += " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

}  // namespace mxr::testing
