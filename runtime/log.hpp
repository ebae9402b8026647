// Logging through spdlog: one logger per node, named by its id, and "mxr" for the runtime,
// all writing to the same sinks (stderr, and a file when asked) at one level. graphrun sets
// the level from --log-level, --quiet (errors only) or MXR_LOG_LEVEL; an application
// embedding mxr calls configure_logging itself.
//
// A warning that could repeat every frame (a lossless edge dropping, a camera that stopped
// delivering, a refinement falling back) is a WarnOnce: the first one is logged, the rest
// are counted, and summary() at close logs how many there were.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <spdlog/spdlog.h>
#include <string>
#include <string_view>

namespace mxr {

struct LogConfig {
  spdlog::level::level_enum level = spdlog::level::info;
  std::string file;  // also write here ("" = stderr only)
};

// Applies to every logger, those already made included. Throws mxr::Error when the file
// cannot be opened.
void configure_logging(const LogConfig& config);
// trace, debug, info, warn, error, off (also "warning", "critical").
std::optional<spdlog::level::level_enum> parse_log_level(std::string_view name);
// The level from MXR_LOG_LEVEL, when it is set and valid.
std::optional<spdlog::level::level_enum> log_level_from_env();

// A logger with the configured sinks and level; not registered with spdlog by name, so
// two graphs in one process may have nodes of the same id.
std::shared_ptr<spdlog::logger> make_logger(const std::string& name);
spdlog::logger& runtime_log();

class WarnOnce {
 public:
  explicit WarnOnce(std::string what) : what_(std::move(what)) {}

  template <class... Args>
  void operator()(spdlog::logger& log, fmt::format_string<Args...> detail, Args&&... args) {
    if (count_++ == 0)
      log.warn("{}: {} (further ones are counted, not logged)", what_, fmt::format(detail, std::forward<Args>(args)...));
  }
  void operator()(spdlog::logger& log) {
    if (count_++ == 0) log.warn("{} (further ones are counted, not logged)", what_);
  }
  std::int64_t count() const { return count_; }
  // "what: 37 times in all", when it happened more than once.
  void summary(spdlog::logger& log) const {
    if (count_ > 1) log.warn("{}: {} times in all", what_, count_);
  }

 private:
  std::string what_;
  std::int64_t count_ = 0;
};

}  // namespace mxr
