// graphs/hand_ar.json end to end (issue 12 section 7): 640x480, 64 disparities, rendered
// offscreen (EGL), the video written. Unpaced throughput and, with the source paced at
// 60 fps over 900 frames, source-to-sink latency p50 / p99 (the histogram of every sink:
// the video, behind the render, is the last), each with the vision pool at 1 and 2
// threads. One iteration is one whole run; run it from the repository root:
//
//   build/bin/bench_hand_ar --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// The per-node table of the last run of each case goes to stderr (which node is slowest).
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"

namespace {

namespace fs = std::filesystem;
using mxr::json;

// hand_ar.json as shipped, the vision pool at `threads`, the source at `fps` (0: unpaced)
// for `frames`, the outputs in a scratch folder.
json hand_ar(int threads, int frames, double fps) {
  std::ifstream in("graphs/hand_ar.json");
  if (!in) throw mxr::Error("run bench_hand_ar from the repository root (graphs/hand_ar.json)");
  json g = json::parse(in);
  g["partitions"]["vision"]["threads"] = threads;
  const fs::path out = fs::temp_directory_path() / "mxr_bench_hand_ar";
  fs::create_directories(out);
  for (json& n : g["nodes"]) {
    if (n["id"] == "cam") n["params"]["count"] = frames, n["params"]["fps"] = fps;
    if (n["type"] == "sink.video" || n["type"] == "sink.jsonl")
      n["params"]["path"] = (out / (n["id"].get<std::string>() + (n["type"] == "sink.video" ? ".avi" : ".jsonl"))).string();
  }
  return g;
}

void run_graph(benchmark::State& state, int frames, double fps) {
  const int threads = static_cast<int>(state.range(0));
  const mxr::Graph graph = mxr::load_graph_text(hand_ar(threads, frames, fps).dump(), "graphs/hand_ar.json",
                                                mxr::builtin_registry());
  mxr::RunStats stats;
  for (auto _ : state) {
    mxr::Scheduler s(graph);
    s.open();  // builds the nodes and the GL context: not part of a frame's cost
    const auto start = std::chrono::steady_clock::now();
    s.run();
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    stats = s.stats();
  }
  state.counters["fps"] = stats.frames / stats.wall_s;
  state.counters["latency_p50_ms"] = stats.latency.percentile_ms(0.5);
  state.counters["latency_p99_ms"] = stats.latency.percentile_ms(0.99);
  std::cerr << "hand_ar (" << threads << " vision threads, " << frames << " frames"
            << (fps > 0 ? " at " + std::to_string(fps) + " fps" : std::string(" unpaced")) << ")\n"
            << stats.table() << '\n';
}

void BM_HandArUnpaced(benchmark::State& state) { run_graph(state, 300, 0); }
void BM_HandArPaced60(benchmark::State& state) { run_graph(state, 900, 60); }

}  // namespace

BENCHMARK(BM_HandArUnpaced)->Arg(1)->Arg(2)->ArgName("threads")->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HandArPaced60)->Arg(1)->Arg(2)->ArgName("threads")->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
