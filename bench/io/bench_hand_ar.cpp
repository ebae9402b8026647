// graphs/hand_ar.json end to end (issue 12 section 7): 640x480, 64 disparities, rendered
// offscreen (EGL), the video written. Unpaced throughput and, with the source paced at
// 60 fps over 900 frames, source-to-sink latency p50 / p99 (the histogram of every sink:
// the video, behind the render, is the last), each with the vision pool at 1 and 2
// threads; beside them BM_HandArSequentialLoop, the same work as a hand-written loop on one
// thread (hand_ar_loop.hpp), unpaced over as many frames. After its run the loop's spheres
// and events are compared with the unpaced graph's of the same process, and a difference
// fails the case. One iteration is one whole run; run it from the repository root:
//
//   build/bin/bench_hand_ar --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// The per-node table of the last run of each case goes to stderr (which node is slowest).
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "bench/io/hand_ar_loop.hpp"
#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"

namespace {

namespace fs = std::filesystem;
using mxr::json;

constexpr int kUnpacedFrames = 300;

fs::path scratch() { return fs::temp_directory_path() / "mxr_bench_hand_ar"; }

// hand_ar.json as shipped, the vision pool at `threads`, the source at `fps` (0: unpaced)
// for `frames`, the outputs in the scratch folder `out`.
json hand_ar(int threads, int frames, double fps, const fs::path& out) {
  std::ifstream in("graphs/hand_ar.json");
  if (!in) throw mxr::Error("run bench_hand_ar from the repository root (graphs/hand_ar.json)");
  json g = json::parse(in);
  g["partitions"]["vision"]["threads"] = threads;
  fs::create_directories(out);
  for (json& n : g["nodes"]) {
    if (n["id"] == "cam") n["params"]["count"] = frames, n["params"]["fps"] = fps;
    if (n["type"] == "sink.video" || n["type"] == "sink.jsonl")
      n["params"]["path"] = (out / (n["id"].get<std::string>() + (n["type"] == "sink.video" ? ".avi" : ".jsonl"))).string();
  }
  return g;
}

mxr::Graph load(const json& g) { return mxr::load_graph_text(g.dump(), "graphs/hand_ar.json", mxr::builtin_registry()); }

// Whether an unpaced graph case has written its logs in scratch() / "graph" (this process).
bool graph_logs = false;

void run_graph(benchmark::State& state, int frames, double fps) {
  const int threads = static_cast<int>(state.range(0));
  const mxr::Graph graph = load(hand_ar(threads, frames, fps, scratch() / (fps > 0 ? "paced" : "graph")));
  mxr::RunStats stats;
  for (auto _ : state) {
    mxr::Scheduler s(graph);
    s.open();  // builds the nodes and the GL context: not part of a frame's cost
    const auto start = std::chrono::steady_clock::now();
    s.run();
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    stats = s.stats();
  }
  graph_logs = graph_logs || fps == 0;
  state.counters["fps"] = stats.frames / stats.wall_s;
  state.counters["latency_p50_ms"] = stats.latency.percentile_ms(0.5);
  state.counters["latency_p99_ms"] = stats.latency.percentile_ms(0.99);
  std::cerr << "hand_ar (" << threads << " vision threads, " << frames << " frames"
            << (fps > 0 ? " at " + std::to_string(fps) + " fps" : std::string(" unpaced")) << ")\n"
            << stats.table() << '\n';
}

void BM_HandArUnpaced(benchmark::State& state) { run_graph(state, kUnpacedFrames, 0); }
void BM_HandArPaced60(benchmark::State& state) { run_graph(state, 900, 60); }

// The reference: hand_ar's work as one thread's loop, its settings from the same file.
void BM_HandArSequentialLoop(benchmark::State& state) {
  const fs::path out = scratch() / "loop";
  const mxr::Graph graph = load(hand_ar(1, kUnpacedFrames, 0, out));
  double fps = 0;
  for (auto _ : state) {
    mxr::bench::HandArLoop loop(graph, true);  // opens what the nodes' open() would
    const auto start = std::chrono::steady_clock::now();
    const std::int64_t frames = loop.run();
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(seconds);
    fps = static_cast<double>(frames) / seconds;
  }
  state.counters["fps"] = fps;
  if (!graph_logs) return state.SetLabel("not compared with the graph (run BM_HandArUnpaced in the same process)");
  for (const char* log : {"spheres.jsonl", "events.jsonl"})
    if (const std::string diff = mxr::bench::compare_logs((out / log).string(), (scratch() / "graph" / log).string());
        !diff.empty())
      return state.SkipWithError(("the loop and the graph differ: " + diff).c_str());
  state.SetLabel("spheres and events equal the graph's");
}

}  // namespace

BENCHMARK(BM_HandArUnpaced)->Arg(1)->Arg(2)->ArgName("threads")->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HandArPaced60)->Arg(1)->Arg(2)->ArgName("threads")->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HandArSequentialLoop)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
