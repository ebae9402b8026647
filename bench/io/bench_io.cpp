// The synthetic sources, one thread, per stereo frame at 640x480: source.synthetic_ar
// (the applications' default input; goal: <= 3 ms, so it is never the bottleneck) beside
// the floor of any source (copying two VGA frames and a disparity map) and the older
// source.synthetic_stereo (a ball before a wall). BM_SyntheticAr/0 draws the left view alone,
// as source.synthetic_ar does when nothing reads the rest.
//
//   build/bin/bench_io --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>

#include "nodes/io/synthetic_ar.hpp"
#include "nodes/io/synthetic_stereo.hpp"

namespace {

// Arg 1: everything; 0: the left view alone, as an AR application reads it.
void BM_SyntheticAr(benchmark::State& state) {
  cv::setNumThreads(1);
  const mxr::SyntheticArRenderer renderer{mxr::SyntheticArOptions{}};
  const bool all = state.range(0) != 0;
  const mxr::SyntheticArParts drawn{.right = all, .truth = all};
  mxr::SyntheticArFrame frame;
  std::int64_t n = 0;
  for (auto _ : state) {
    renderer.render(n, frame, drawn);
    n = (n + 1) % 300;  // the whole path: the hand in and out of view, near and far
    benchmark::DoNotOptimize(frame.left.data);
  }
  state.SetLabel(all ? "640x480 stereo + truth, the hand's whole path" : "640x480 left view alone, the hand's whole path");
}

void BM_SyntheticStereo(benchmark::State& state) {
  cv::setNumThreads(1);
  const mxr::SyntheticStereoRenderer renderer{mxr::SyntheticScene{}};
  cv::Mat left, right, disparity;
  std::int64_t n = 0;
  for (auto _ : state) {
    renderer.render(n++, left, right, &disparity);
    benchmark::DoNotOptimize(left.data);
  }
  state.SetLabel("640x480 stereo + disparity, ball before a wall");
}

void BM_CopyFloor(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat a(480, 640, CV_8UC3, cv::Scalar::all(90)), d(480, 640, CV_32F, cv::Scalar(1));
  cv::Mat l, r, dd;
  for (auto _ : state) {
    a.copyTo(l);
    a.copyTo(r);
    d.copyTo(dd);
    benchmark::DoNotOptimize(l.data);
  }
  state.SetLabel("copy two BGR frames and a float map");
}

}  // namespace

BENCHMARK(BM_SyntheticAr)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SyntheticStereo)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CopyFloor)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
