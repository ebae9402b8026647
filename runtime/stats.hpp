// Run statistics: per node fired / dropped counts and process-time mean, p50, p99; per edge
// the queue's fill now and its high-water mark; per frame source-to-sink latency. Times go
// into log-scale histograms (about 3% resolution), so recording never allocates.
#pragma once

#include <array>
#include <cstdint>
#include <fstream>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "runtime/port_types.hpp"

namespace mxr {

class Histogram {
 public:
  void add(Nanos ns);
  std::int64_t count() const { return count_; }
  double mean_ms() const { return count_ ? static_cast<double>(sum_) / count_ / 1e6 : 0; }
  double percentile_ms(double q) const;  // q in [0, 1]
  void merge(const Histogram& other);
  // What was added since `earlier`, a snapshot of this same histogram (a window of a run).
  void subtract(const Histogram& earlier);

 private:
  static constexpr int kSubBuckets = 32;  // per power of two
  static constexpr int kBuckets = 64 * kSubBuckets;
  static int bucket(Nanos ns);
  static double bucket_value(int b);
  std::array<std::uint32_t, kBuckets> counts_{};
  std::int64_t count_ = 0;
  Nanos sum_ = 0;
};

struct NodeStats {
  std::string id, type;
  std::int64_t fired = 0, dropped = 0, errors = 0;
  Histogram process;
};

struct EdgeStats {
  std::string from, to;
  // pushed = delivered + dropped + queued: what the consumer took, what was thrown away
  // (policy, stale join input, stall relief, closed consumer), what waits.
  std::int64_t pushed = 0, delivered = 0, dropped = 0;
  std::size_t queued = 0;      // packets waiting when the snapshot was taken
  std::size_t high_water = 0;  // the most that ever waited
  int capacity = 0;
};

struct RunStats {
  std::int64_t frames = 0;  // packets emitted by sources
  double wall_s = 0;
  double cpu_s = 0;              // CPU time of the whole process over the run, all its threads
  std::int64_t peak_rss_kb = 0;  // the process's resident peak so far (all of it, not only the run)
  std::int64_t wakeups = 0;      // times a scheduler thread woke from sleep (a timer or a wake)
  std::vector<NodeStats> nodes;
  std::vector<EdgeStats> edges;
  Histogram latency;

  json to_json() const;
  std::string table() const;
};

// CPU time of this process so far, s (every thread); its peak resident size, kB.
double process_cpu_s();
std::int64_t process_peak_rss_kb();

// One firing, for --trace (Chrome trace-event JSON, opens in Perfetto).
struct TraceEvent {
  int node = 0;
  int thread = 0;
  std::int64_t seq = 0;
  Nanos start = 0, duration = 0;
  bool close = false;  // the node's close(), at end of stream
};

// Streams trace events to a file as they happen, so a long run keeps none in memory.
// Thread-safe (its own lock). The file is a whole trace once finish() has run; a run that
// died before that leaves a truncated one.
class TraceWriter {
 public:
  // {id, type} per node index. Throws mxr::Error when the file cannot be written.
  TraceWriter(const std::string& path, std::vector<std::pair<std::string, std::string>> nodes);
  void set_origin(Nanos origin);  // event times are written relative to this
  void add(const TraceEvent& event);
  // Ends the file; throws mxr::Error if anything could not be written.
  void finish();

 private:
  std::mutex mutex_;
  std::string path_;
  std::ofstream out_;
  std::vector<std::string> names_, close_names_, types_;  // JSON strings, quoted
  std::string buffer_;
  Nanos origin_ = 0;
  bool first_ = true;
};

}  // namespace mxr
