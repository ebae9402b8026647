#include "runtime/log.hpp"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/dist_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <vector>

#include "runtime/error.hpp"

namespace mxr {

namespace {

// Every logger writes to one distributing sink, whose outputs configure_logging may change
// while others log; the loggers made so far are kept so that a new level reaches them.
struct LogState {
  std::mutex mutex;
  std::shared_ptr<spdlog::sinks::dist_sink_mt> sink = std::make_shared<spdlog::sinks::dist_sink_mt>();
  spdlog::sink_ptr stderr_sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  spdlog::level::level_enum level = spdlog::level::info;
  std::vector<std::weak_ptr<spdlog::logger>> loggers;

  LogState() {
    stderr_sink->set_pattern("[%H:%M:%S.%e] %^%l%$ [%n] %v");
    sink->add_sink(stderr_sink);
    if (auto env = log_level_from_env()) level = *env;
    else if (const char* v = std::getenv("MXR_LOG_LEVEL"))
      spdlog::logger("mxr", sink).warn("MXR_LOG_LEVEL={} is not a level (trace, debug, info, warn, error, off); using info", v);
  }
};

LogState& state() {
  static LogState s;
  return s;
}

}  // namespace

std::optional<spdlog::level::level_enum> parse_log_level(std::string_view name) {
  using L = spdlog::level::level_enum;
  static const std::pair<std::string_view, L> kNames[] = {
      {"trace", L::trace}, {"debug", L::debug}, {"info", L::info},         {"warn", L::warn},
      {"warning", L::warn}, {"error", L::err},  {"critical", L::critical}, {"off", L::off}};
  for (const auto& [n, l] : kNames)
    if (n == name) return l;
  return std::nullopt;
}

std::optional<spdlog::level::level_enum> log_level_from_env() {
  const char* v = std::getenv("MXR_LOG_LEVEL");
  return v ? parse_log_level(v) : std::nullopt;
}

void configure_logging(const LogConfig& config) {
  LogState& s = state();
  std::lock_guard<std::mutex> lock(s.mutex);
  std::vector<spdlog::sink_ptr> sinks = {s.stderr_sink};
  if (!config.file.empty()) {
    try {
      auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(config.file, true);
      file->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] [%n] %v");
      sinks.push_back(file);
    } catch (const spdlog::spdlog_ex& e) {
      throw Error("cannot open log file '" + config.file + "': " + e.what());
    }
  }
  s.sink->set_sinks(std::move(sinks));
  s.level = config.level;
  std::erase_if(s.loggers, [](const auto& w) { return w.expired(); });
  for (const auto& w : s.loggers)
    if (auto l = w.lock()) l->set_level(s.level);
}

std::shared_ptr<spdlog::logger> make_logger(const std::string& name) {
  LogState& s = state();
  std::lock_guard<std::mutex> lock(s.mutex);
  auto l = std::make_shared<spdlog::logger>(name, s.sink);
  l->set_level(s.level);
  l->flush_on(spdlog::level::warn);
  std::erase_if(s.loggers, [](const auto& w) { return w.expired(); });
  s.loggers.push_back(l);
  return l;
}

spdlog::logger& runtime_log() {
  static std::shared_ptr<spdlog::logger> log = make_logger("mxr");
  return *log;
}

}  // namespace mxr
