// Stereo speed at VGA, 64 disparities: mxr's block matcher beside cv::StereoBM (same
// window, prefilter and postfilters) and cv::StereoSGBM, threads 1 and 2; rectification
// (remap of both images). Thesis Table 5.1: "Find Disparity Map" 7.956 ms at VGA on a
// Core 2 Quad (OpenCV's StereoBM of 2011).
//
//   build-stereo/bin/bench_stereo --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/stereo/block_match.hpp"
#include "nodes/stereo/calibrate.hpp"
#include "tests/stereo/synthetic.hpp"

namespace {

constexpr double kThesisVgaMs = 7.956;

const mxr::test::StereoPair& vga_pair() {
  static const mxr::test::StereoPair pair =
      mxr::test::planes_with_patch({640, 480}, 20, 52, {240, 140, 180, 160});
  return pair;
}

mxr::stereo::Prefilter prefilter(int64_t i) {
  return i == 0 ? mxr::stereo::Prefilter::XSobel : mxr::stereo::Prefilter::NormalizedResponse;
}

void label(benchmark::State& state) {
  state.SetLabel(std::string(state.range(2) == 0 ? "xsobel" : "normalized_response") + " " +
                 std::to_string(state.range(0)) + "x" + std::to_string(state.range(0)) + " threads " +
                 std::to_string(state.range(1)));
  state.counters["thesis_vga_ms"] = kThesisVgaMs;
}

// args: block size, threads, prefilter (0 xsobel, 1 normalized_response)
void BM_mxr_block_match(benchmark::State& state) {
  mxr::stereo::BlockMatchParams p;
  p.num_disparities = 64;
  p.block_size = static_cast<int>(state.range(0));
  p.threads = static_cast<int>(state.range(1));
  p.prefilter = prefilter(state.range(2));
  // The prefilters use OpenCV's own functions: give them the same thread count.
  cv::setNumThreads(p.threads);
  mxr::stereo::BlockMatcher matcher(p);
  const auto& pair = vga_pair();  // rendered once, outside the timing
  cv::Mat disparity;
  for (auto _ : state) {
    matcher.compute(pair.left, pair.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  label(state);
}

void BM_cv_StereoBM(benchmark::State& state) {
  cv::setNumThreads(static_cast<int>(state.range(1)));
  auto bm = cv::StereoBM::create(64, static_cast<int>(state.range(0)));
  bm->setPreFilterType(state.range(2) == 0 ? cv::StereoBM::PREFILTER_XSOBEL
                                           : cv::StereoBM::PREFILTER_NORMALIZED_RESPONSE);
  bm->setTextureThreshold(10);
  bm->setUniquenessRatio(15);
  const auto& pair = vga_pair();
  cv::Mat disparity;
  for (auto _ : state) {
    bm->compute(pair.left, pair.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  label(state);
}

// args: block size, threads
void BM_cv_StereoSGBM(benchmark::State& state) {
  cv::setNumThreads(static_cast<int>(state.range(1)));
  const int b = static_cast<int>(state.range(0));
  auto sgbm = cv::StereoSGBM::create(0, 64, b, 8 * b * b, 32 * b * b, -1, 31, 10);
  const auto& pair = vga_pair();
  cv::Mat disparity;
  for (auto _ : state) {
    sgbm->compute(pair.left, pair.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  state.SetLabel(std::to_string(b) + "x" + std::to_string(b) + " threads " + std::to_string(state.range(1)));
}

// Both BGR images through the rig's maps (CV_16SC2, bilinear), as stereo.rectify does.
void BM_rectify_remap(benchmark::State& state) {
  cv::setNumThreads(static_cast<int>(state.range(0)));
  mxr::Rig rig;
  rig.image_size = {640, 480};
  rig.K1 = (cv::Mat_<double>(3, 3) << 535, 0, 320, 0, 535, 240, 0, 0, 1);
  rig.K2 = rig.K1.clone();
  rig.D1 = (cv::Mat_<double>(1, 5) << -0.27, 0.05, 0, 0, 0);
  rig.D2 = rig.D1.clone();
  cv::Rodrigues(cv::Vec3d(0.005, -0.01, 0.002), rig.R);
  rig.T = (cv::Mat_<double>(3, 1) << -0.08, 0, 0);
  cv::stereoRectify(rig.K1, rig.D1, rig.K2, rig.D2, rig.image_size, rig.R, rig.T, rig.R1, rig.R2,
                    rig.P1, rig.P2, rig.Q, cv::CALIB_ZERO_DISPARITY, 0);
  mxr::stereo::build_rectify_maps(rig);
  cv::Mat left, right, l, r;
  cv::cvtColor(vga_pair().left, left, cv::COLOR_GRAY2BGR);
  cv::cvtColor(vga_pair().right, right, cv::COLOR_GRAY2BGR);
  for (auto _ : state) {
    cv::remap(left, l, rig.map1x, rig.map1y, cv::INTER_LINEAR);
    cv::remap(right, r, rig.map2x, rig.map2y, cv::INTER_LINEAR);
    benchmark::DoNotOptimize(r.data);
  }
  state.SetLabel("640x480 BGR, both images, threads " + std::to_string(state.range(0)));
}

void matcher_args(benchmark::internal::Benchmark* b) {
  for (int prefilter : {0, 1})
    for (int block : {9, 15})
      for (int threads : {1, 2}) b->Args({block, threads, prefilter});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

}  // namespace

BENCHMARK(BM_mxr_block_match)->Apply(matcher_args);
BENCHMARK(BM_cv_StereoBM)->Apply(matcher_args);
BENCHMARK(BM_cv_StereoSGBM)->Args({5, 1})->Args({5, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_rectify_remap)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
