#include "runtime/stats.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>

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

json RunStats::to_json() const {
  json j = {{"frames", frames}, {"wall_s", wall_s}, {"nodes", json::object()}};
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
  return out;
}

json trace_json(const std::vector<TraceEvent>& events, const std::vector<NodeStats>& nodes,
                Nanos origin) {
  json list = json::array();
  for (const TraceEvent& e : events)
    list.push_back({{"name", e.close ? nodes[e.node].id + " (close)" : nodes[e.node].id},
                    {"cat", nodes[e.node].type},
                    {"ph", "X"},
                    {"pid", 1},
                    {"tid", e.thread},
                    {"ts", static_cast<double>(e.start - origin) / 1e3},
                    {"dur", static_cast<double>(e.duration) / 1e3},
                    {"args", {{"seq", e.seq}}}});
  return {{"traceEvents", list}, {"displayTimeUnit", "ms"}};
}

}  // namespace mxr
