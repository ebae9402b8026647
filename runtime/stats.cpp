#include "runtime/stats.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <sys/resource.h>

namespace mxr {

int Histogram::bucket(Nanos ns) {
  auto v = static_cast<std::uint64_t>(std::max<Nanos>(ns, 1));
  int exp = 63 - std::countl_zero(v);  // floor(log2 v)
  if (exp < 5) return static_cast<int>(v);  // exact below 32 ns
  int sub = static_cast<int>((v >> (exp - 5)) & (kSubBuckets - 1));
  return std::min(exp * kSubBuckets + sub, kBuckets - 1);
}

double Histogram::bucket_value(int b) {
  if (b < 5 * kSubBuckets) return b;
  int exp = b / kSubBuckets, sub = b % kSubBuckets;
  // Middle of the bucket.
  return std::ldexp(1.0 + (sub + 0.5) / kSubBuckets, exp);
}

void Histogram::add(Nanos ns) {
  ++counts_[bucket(ns)];
  ++count_;
  sum_ += ns;
}

double Histogram::percentile_ms(double q) const {
  if (count_ == 0) return 0;
  auto rank = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(count_)));
  rank = std::clamp<std::int64_t>(rank, 1, count_);
  std::int64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[b];
    if (seen >= rank) return bucket_value(b) / 1e6;
  }
  return bucket_value(kBuckets - 1) / 1e6;
}

void Histogram::merge(const Histogram& other) {
  for (int b = 0; b < kBuckets; ++b) counts_[b] += other.counts_[b];
  count_ += other.count_;
  sum_ += other.sum_;
}

void Histogram::subtract(const Histogram& earlier) {
  for (int b = 0; b < kBuckets; ++b) counts_[b] -= std::min(counts_[b], earlier.counts_[b]);
  count_ -= std::min(count_, earlier.count_);
  sum_ -= std::min(sum_, earlier.sum_);
}

double process_cpu_s() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

std::int64_t process_peak_rss_kb() {
  rusage u{};
  return getrusage(RUSAGE_SELF, &u) == 0 ? u.ru_maxrss : 0;  // Linux gives kB
}

json RunStats::to_json() const {
  json j = {{"frames", frames},
            {"wall_s", wall_s},
            {"cpu_s", cpu_s},
            {"peak_rss_kb", peak_rss_kb},
            {"wakeups", wakeups},
            {"nodes", json::object()}};
  for (const NodeStats& n : nodes)
    j["nodes"][n.id] = {{"type", n.type},
                        {"fired", n.fired},
                        {"dropped", n.dropped},
                        {"errors", n.errors},
                        {"mean_ms", n.process.mean_ms()},
                        {"p50_ms", n.process.percentile_ms(0.5)},
                        {"p99_ms", n.process.percentile_ms(0.99)}};
  j["edges"] = json::array();
  for (const EdgeStats& e : edges)
    j["edges"].push_back({{"from", e.from},
                          {"to", e.to},
                          {"pushed", e.pushed},
                          {"delivered", e.delivered},
                          {"dropped", e.dropped},
                          {"queued", e.queued},
                          {"high_water", e.high_water},
                          {"capacity", e.capacity}});
  j["latency_ms"] = {{"p50", latency.percentile_ms(0.5)}, {"p99", latency.percentile_ms(0.99)}};
  return j;
}

std::string RunStats::table() const {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-18s %-24s %9s %8s %6s %9s %9s %9s\n", "node", "type", "fired",
                "dropped", "errors", "mean ms", "p50 ms", "p99 ms");
  out += line;
  for (const NodeStats& n : nodes) {
    std::snprintf(line, sizeof line, "%-18s %-24s %9lld %8lld %6lld %9.3f %9.3f %9.3f\n", n.id.c_str(),
                  n.type.c_str(), static_cast<long long>(n.fired), static_cast<long long>(n.dropped),
                  static_cast<long long>(n.errors), n.process.mean_ms(), n.process.percentile_ms(0.5),
                  n.process.percentile_ms(0.99));
    out += line;
  }
  out += "\n";
  std::snprintf(line, sizeof line, "%-36s %9s %8s %6s %10s\n", "edge", "pushed", "dropped", "queued", "high-water");
  out += line;
  for (const EdgeStats& e : edges) {
    std::string name = e.from + " -> " + e.to;
    std::snprintf(line, sizeof line, "%-36s %9lld %8lld %6zu %6zu / %-3d\n", name.c_str(),
                  static_cast<long long>(e.pushed), static_cast<long long>(e.dropped), e.queued, e.high_water,
                  e.capacity);
    out += line;
  }
  std::snprintf(line, sizeof line, "\n%lld frames in %.3f s (%.1f fps); latency p50 %.3f ms, p99 %.3f ms\n",
                static_cast<long long>(frames), wall_s, wall_s > 0 ? frames / wall_s : 0.0,
                latency.percentile_ms(0.5), latency.percentile_ms(0.99));
  out += line;
  std::snprintf(line, sizeof line, "process CPU %.3f s (%.0f %% of one core); peak RSS %.1f MB; %lld scheduler wake-ups\n",
                cpu_s, wall_s > 0 ? 100 * cpu_s / wall_s : 0.0, static_cast<double>(peak_rss_kb) / 1024,
                static_cast<long long>(wakeups));
  out += line;
  return out;
}

TraceWriter::TraceWriter(const std::string& path, std::vector<std::pair<std::string, std::string>> nodes)
    : path_(path), out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_) throw Error("cannot write trace file '" + path + "'");
  for (const auto& [id, type] : nodes) {
    names_.push_back(json(id).dump());
    close_names_.push_back(json(id + " (close)").dump());
    types_.push_back(json(type).dump());
  }
  out_ << "{\"displayTimeUnit\": \"ms\", \"traceEvents\": [\n";
}

void TraceWriter::set_origin(Nanos origin) {
  std::lock_guard<std::mutex> lock(mutex_);
  origin_ = origin;
}

void TraceWriter::add(const TraceEvent& e) {
  // Written in blocks of about 64 kB, so the file lags the run by at most that.
  char line[160];
  std::lock_guard<std::mutex> lock(mutex_);
  const auto n = static_cast<std::size_t>(e.node);
  int len = std::snprintf(line, sizeof line, "\"ph\": \"X\", \"pid\": 1, \"tid\": %d, \"ts\": %.3f, \"dur\": %.3f, \"args\": {\"seq\": %lld}}",
                          e.thread, static_cast<double>(e.start - origin_) / 1e3, static_cast<double>(e.duration) / 1e3,
                          static_cast<long long>(e.seq));
  buffer_ += first_ ? "{\"name\": " : ",\n{\"name\": ";
  buffer_ += e.close ? close_names_[n] : names_[n];
  buffer_ += ", \"cat\": ";
  buffer_ += types_[n];
  buffer_ += ", ";
  buffer_.append(line, static_cast<std::size_t>(std::max(0, std::min(len, static_cast<int>(sizeof line) - 1))));
  first_ = false;
  if (buffer_.size() >= (1 << 16)) {
    out_ << buffer_;
    out_.flush();
    buffer_.clear();
  }
}

void TraceWriter::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  out_ << buffer_ << "\n]}\n";
  buffer_.clear();
  out_.close();
  if (!out_) throw Error("could not write all of trace file '" + path_ + "'");
}

}  // namespace mxr
