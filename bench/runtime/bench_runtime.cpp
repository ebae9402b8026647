// Runtime overhead, side by side with the plain loop that does the same work:
//
//   chain:   source.counter -> 10 x util.passthrough -> sink.null, 10^6 packets,
//            threads 1 and 2; reported in microseconds per node firing, of wall time
//            and of the process's CPU time (all threads; steadier on a loaded machine).
//   heavy:   two independent chains source -> 2 x util.fault (1 ms of work a packet) ->
//            sink.null, 100 packets each, on 1 and 2 threads: the 2-thread speed-up.
//   fan-out: one 640x480 BGR frame -> 4 x sink.null; per frame, beside copying the
//            frame to 4 consumers (what a runtime without shared packets does).
//
//   build/bin/bench_runtime --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <opencv2/core.hpp>

#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"

namespace {

using mxr::json;

const mxr::Registry& registry() {
  static const mxr::Registry r = [] {
    mxr::Registry reg;
    mxr::register_vision_types(reg.port_types());
    mxr::register_io_nodes(reg);
    mxr::register_util_nodes(reg);
    return reg;
  }();
  return r;
}

json chain(std::int64_t packets, int threads, int length) {
  json nodes = json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", packets}}}}});
  json edges = json::array();
  std::string prev = "src.value";
  for (int i = 0; i < length; ++i) {
    std::string id = "p" + std::to_string(i);
    nodes.push_back({{"id", id}, {"type", "util.passthrough"}});
    edges.push_back({{"from", prev}, {"to", id + ".in"}});
    prev = id + ".out";
  }
  nodes.push_back({{"id", "sink"}, {"type", "sink.null"}});
  edges.push_back({{"from", prev}, {"to", "sink.in"}});
  for (auto& n : nodes) n["partition"] = "pool";
  return {{"format", "mxr.graph"}, {"version", 1}, {"partitions", {{"pool", {{"threads", threads}}}}},
          {"nodes", nodes}, {"edges", edges}};
}

void run_graph(const json& doc) {
  mxr::Graph g = mxr::load_graph_text(doc.dump(), "bench.json", registry());
  mxr::Scheduler s(g);
  s.open();
  s.run();
}

// User + system time of every thread of the process so far.
double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) / 1e6; };
  return s(u.ru_utime) + s(u.ru_stime);
}

void BM_Chain(benchmark::State& state) {
  const std::int64_t packets = state.range(0);
  const int threads = static_cast<int>(state.range(1));
  const json doc = chain(packets, threads, 10);
  double cpu = 0;
  for (auto _ : state) {
    double before = process_cpu_s();
    run_graph(doc);
    cpu += process_cpu_s() - before;
  }
  const double firings = static_cast<double>(packets) * 12 * static_cast<double>(state.iterations());  // source + 10 + sink
  state.counters["us_per_firing"] = benchmark::Counter(firings, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["cpu_us_per_firing"] = cpu * 1e6 / firings;
}

// Two chains that share nothing, each node firing 1 ms of work: on 2 threads they should
// take half the time they take on 1.
void BM_TwoHeavyChains(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const std::int64_t packets = 100;
  json nodes = json::array(), edges = json::array();
  for (const char* c : {"a", "b"}) {
    std::string src = std::string("src_") + c, prev = src + ".value";
    nodes.push_back({{"id", src}, {"type", "source.counter"}, {"partition", "pool"}, {"params", {{"count", packets}}}});
    for (int i = 0; i < 2; ++i) {
      std::string id = std::string("work_") + c + std::to_string(i);
      nodes.push_back({{"id", id}, {"type", "util.fault"}, {"partition", "pool"}, {"params", {{"busy_us", 1000}}}});
      edges.push_back({{"from", prev}, {"to", id + ".in"}});
      prev = id + ".out";
    }
    nodes.push_back({{"id", std::string("sink_") + c}, {"type", "sink.null"}, {"partition", "pool"}});
    edges.push_back({{"from", prev}, {"to", std::string("sink_") + c + ".in"}});
  }
  json doc = {{"format", "mxr.graph"}, {"version", 1}, {"partitions", {{"pool", {{"threads", threads}}}}},
              {"nodes", nodes}, {"edges", edges}};
  for (auto _ : state) run_graph(doc);
}

// The same work without a runtime: 12 virtual calls per packet passing a shared value.
struct Stage {
  virtual ~Stage() = default;
  virtual std::shared_ptr<const std::int64_t> process(std::shared_ptr<const std::int64_t> v) = 0;
};
struct PassStage final : Stage {
  std::shared_ptr<const std::int64_t> process(std::shared_ptr<const std::int64_t> v) override { return v; }
};

void BM_ChainPlainLoop(benchmark::State& state) {
  const std::int64_t packets = state.range(0);
  std::vector<std::unique_ptr<Stage>> stages;
  for (int i = 0; i < 11; ++i) stages.push_back(std::make_unique<PassStage>());
  for (auto _ : state) {
    for (std::int64_t i = 0; i < packets; ++i) {
      auto v = std::make_shared<const std::int64_t>(i);
      for (auto& s : stages) v = s->process(std::move(v));
      benchmark::DoNotOptimize(v);
    }
  }
  state.counters["us_per_firing"] = benchmark::Counter(
      static_cast<double>(packets) * 12 * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_FanOut4(benchmark::State& state) {
  const std::int64_t frames = 20000;
  json nodes = json::array({{{"id", "src"}, {"type", "source.test_pattern"}, {"partition", "pool"},
                             {"params", {{"pattern", "bars"}, {"width", 640}, {"height", 480}, {"count", frames}}}}});
  json edges = json::array();
  for (int i = 0; i < 4; ++i) {
    std::string id = "sink" + std::to_string(i);
    nodes.push_back({{"id", id}, {"type", "sink.null"}, {"partition", "pool"}});
    edges.push_back({{"from", "src.image"}, {"to", id + ".in"}});
  }
  json doc = {{"format", "mxr.graph"}, {"version", 1}, {"partitions", {{"pool", {{"threads", state.range(0)}}}}},
              {"nodes", nodes}, {"edges", edges}};
  for (auto _ : state) run_graph(doc);
  state.counters["us_per_frame"] = benchmark::Counter(static_cast<double>(frames) * static_cast<double>(state.iterations()),
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// The reference: a copy of the frame for each of 4 consumers.
void BM_FanOut4Copies(benchmark::State& state) {
  cv::Mat frame(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  const std::int64_t frames = 2000;
  for (auto _ : state)
    for (std::int64_t f = 0; f < frames; ++f)
      for (int i = 0; i < 4; ++i) {
        cv::Mat copy = frame.clone();
        benchmark::DoNotOptimize(copy.data);
      }
  state.counters["us_per_frame"] = benchmark::Counter(static_cast<double>(frames) * static_cast<double>(state.iterations()),
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

}  // namespace

BENCHMARK(BM_Chain)->Args({1'000'000, 1})->Args({1'000'000, 2})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_ChainPlainLoop)->Arg(1'000'000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_TwoHeavyChains)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_FanOut4)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_FanOut4Copies)->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
