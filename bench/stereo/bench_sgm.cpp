// mxr's semi-global matcher beside cv::StereoSGBM MODE_SGBM_3WAY (5 paths, OpenCV's
// fastest) and MODE_HH (8 paths, as mxr), threads 1 and 2, at VGA with 64 disparities
// (issue 13's goal: <= 12 ms on 2 threads and <= 0.6x SGBM_3WAY's time), then the scaling
// with image size (320x240 .. 1280x960) and disparity range (32 .. 256) on 2 threads.
// Part of bench_stereo:
//   build/bin/bench_stereo --benchmark_filter='sgm|SGBM' --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// BM_mxr_sgm_vs_SGBM_3WAY times both frame by frame in one loop, for the ratio on a noisy
// host: build/bin/bench_stereo --benchmark_filter=vs_SGBM
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <vector>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include "nodes/stereo/sgm.hpp"
#include "tests/stereo/synthetic.hpp"

namespace {

// The planes-and-patch scene at any size: background disparity 20, the patch 52.
const mxr::test::StereoPair& pair(int width, int height) {
  static std::map<std::pair<int, int>, mxr::test::StereoPair> pairs;
  auto [it, added] = pairs.try_emplace({width, height});
  if (added)
    it->second = mxr::test::planes_with_patch(
        {width, height}, 20, 52, {width * 3 / 8, height * 7 / 24, width * 9 / 32, height / 3});
  return it->second;
}

void label(benchmark::State& state, const std::string& what, int width, int height, int n,
           int threads) {
  state.SetLabel(what + ", " + std::to_string(width) + "x" + std::to_string(height) + ", " +
                 std::to_string(n) + " disparities, threads " + std::to_string(threads));
  state.counters["Mpx_d_per_s"] = benchmark::Counter(
      double(width) * height * n * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}

// args: threads, width, height, disparities[, instruction set (mxr::stereo::Simd)]
void BM_mxr_sgm(benchmark::State& state) {
  const int threads = int(state.range(0)), w = int(state.range(1)), h = int(state.range(2)),
            n = int(state.range(3));
  const auto simd = state.range(4) ? mxr::stereo::Simd(state.range(4)) : mxr::stereo::Simd::Auto;
  mxr::stereo::SgmParams p;
  p.num_disparities = n;
  p.threads = threads;
  // The postfilters use OpenCV's functions (median): give them the same thread count.
  cv::setNumThreads(threads);
  mxr::stereo::SemiGlobalMatcher matcher(p, simd);
  const auto& s = pair(w, h);
  cv::Mat disparity;
  // The first frame faults in the buffers; a stream pays that once, so time the frames
  // after it.
  matcher.compute(s.left, s.right, disparity);
  for (auto _ : state) {
    matcher.compute(s.left, s.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  label(state, std::string("census 9x7, 8 paths, ") + to_string(matcher.simd()), w, h, n, threads);
}

// OpenCV's matcher as both benches configure it: 5x5 blocks, P1 and P2 at OpenCV's usual
// 8 and 32 x the block area, left-right check 1 px, prefilter cap 31, uniqueness 10,
// speckle window 100 within 2.
cv::Ptr<cv::StereoSGBM> opencv_sgbm(int n, int mode) {
  return cv::StereoSGBM::create(0, n, 5, 8 * 25, 32 * 25, 1, 31, 10, 100, 2, mode);
}

// args: threads, width, height, disparities, mode
void BM_cv_StereoSGBM(benchmark::State& state) {
  const int threads = int(state.range(0)), w = int(state.range(1)), h = int(state.range(2)),
            n = int(state.range(3)), mode = int(state.range(4));
  cv::setNumThreads(threads);
  auto sgbm = opencv_sgbm(n, mode);
  const auto& s = pair(w, h);
  cv::Mat disparity;
  sgbm->compute(s.left, s.right, disparity);  // the same warm-up
  for (auto _ : state) {
    sgbm->compute(s.left, s.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  label(state, mode == cv::StereoSGBM::MODE_HH ? "MODE_HH 5x5, 8 paths" : "MODE_SGBM_3WAY 5x5",
        w, h, n, threads);
}

// Both in one loop, alternating frame by frame, so that a noisy host slows both alike:
// the medians of each and of the per-frame ratio (issue 13's goal: <= 0.6).
// args: threads, width, height, disparities
void BM_mxr_sgm_vs_SGBM_3WAY(benchmark::State& state) {
  const int threads = int(state.range(0)), w = int(state.range(1)), h = int(state.range(2)),
            n = int(state.range(3));
  cv::setNumThreads(threads);
  mxr::stereo::SgmParams p;
  p.num_disparities = n;
  p.threads = threads;
  mxr::stereo::SemiGlobalMatcher matcher(p);
  auto sgbm = opencv_sgbm(n, cv::StereoSGBM::MODE_SGBM_3WAY);
  const auto& s = pair(w, h);
  cv::Mat ours, theirs;
  matcher.compute(s.left, s.right, ours);
  sgbm->compute(s.left, s.right, theirs);
  std::vector<double> mxr_ms, cv_ms, ratio;
  const auto ms = [](auto from, auto to) { return std::chrono::duration<double, std::milli>(to - from).count(); };
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    matcher.compute(s.left, s.right, ours);
    const auto t1 = std::chrono::steady_clock::now();
    sgbm->compute(s.left, s.right, theirs);
    const auto t2 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(ours.data);
    benchmark::DoNotOptimize(theirs.data);
    mxr_ms.push_back(ms(t0, t1));
    cv_ms.push_back(ms(t1, t2));
    ratio.push_back(mxr_ms.back() / cv_ms.back());
  }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  state.counters["mxr_ms"] = median(mxr_ms);
  state.counters["sgbm_3way_ms"] = median(cv_ms);
  state.counters["ratio"] = median(ratio);
  label(state, "mxr (" + std::string(to_string(matcher.simd())) + ") vs MODE_SGBM_3WAY", w, h, n, threads);
}

void vga(benchmark::internal::Benchmark* b, bool opencv) {
  for (int threads : {1, 2}) {
    if (!opencv) b->Args({threads, 640, 480, 64, 0});
    else
      for (int mode : {cv::StereoSGBM::MODE_SGBM_3WAY, cv::StereoSGBM::MODE_HH})
        b->Args({threads, 640, 480, 64, mode});
  }
}

// 2 threads: sizes at 64 disparities, then disparity ranges at VGA.
void scaling(benchmark::internal::Benchmark* b, bool opencv) {
  const auto add = [&](int w, int h, int n) {
    if (opencv) b->Args({2, w, h, n, cv::StereoSGBM::MODE_SGBM_3WAY});
    else b->Args({2, w, h, n, 0});
  };
  for (auto [w, h] : {std::pair{320, 240}, {960, 720}, {1280, 960}}) add(w, h, 64);
  for (int n : {32, 128, 256}) add(640, 480, n);
}

// 1 thread, VGA, 64 disparities, each instruction set this CPU has: the plain loops
// (vectorised by the compiler for the baseline x86-64) against the intrinsics.
void instruction_sets(benchmark::internal::Benchmark* b) {
  b->Args({1, 640, 480, 64, int(mxr::stereo::Simd::Baseline)});
  if (__builtin_cpu_supports("avx2")) b->Args({1, 640, 480, 64, int(mxr::stereo::Simd::Avx2)});
  if (__builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512bitalg"))
    b->Args({1, 640, 480, 64, int(mxr::stereo::Simd::Avx512)});
}

}  // namespace

BENCHMARK(BM_mxr_sgm)->Apply(instruction_sets)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_mxr_sgm)->Apply([](auto* b) { vga(b, false); })->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_cv_StereoSGBM)->Apply([](auto* b) { vga(b, true); })->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_mxr_sgm)->Apply([](auto* b) { scaling(b, false); })->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_cv_StereoSGBM)->Apply([](auto* b) { scaling(b, true); })->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_mxr_sgm_vs_SGBM_3WAY)
    ->Apply([](auto* b) {
      for (int threads : {1, 2}) b->Args({threads, 640, 480, 64});
      for (auto [w, h] : {std::pair{320, 240}, {960, 720}, {1280, 960}}) b->Args({2, w, h, 64});
      for (int n : {32, 128, 256}) b->Args({2, 640, 480, n});
    })
    ->MinTime(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
