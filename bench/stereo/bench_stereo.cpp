// Stereo speed at VGA, 64 disparities: mxr's block matcher beside cv::StereoBM (same
// window, prefilter and postfilters: the defaults, or the postfilters as people configure
// them) and cv::StereoSGBM, threads 1 and 2; rectification (remap of both images). Thesis
// Table 5.1: "Find Disparity Map" 7.956 ms at VGA on a Core 2 Quad (OpenCV's StereoBM of
// 2011).
//
//   build-stereo/bin/bench_stereo --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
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
                 std::to_string(state.range(1)) + (state.range(3) ? " postfilters" : ""));
  state.counters["thesis_vga_ms"] = kThesisVgaMs;
}

// The postfilters as people configure them: uniqueness 10 %, speckles up to 100 px within
// 2 px, left-right check 1 px (StereoBM: speckleRange 32 in its 1/16 px, disp12MaxDiff 1).
// Otherwise both matchers' defaults: uniqueness 15 %, no speckle filter, no check.
constexpr int kUniqueness = 10, kSpeckleWindow = 100, kSpeckleRange = 2, kLrCheck = 1;

// args: block size, threads, prefilter (0 xsobel, 1 normalized_response), postfilters
void BM_mxr_block_match(benchmark::State& state) {
  mxr::stereo::BlockMatchParams p;
  p.num_disparities = 64;
  p.block_size = static_cast<int>(state.range(0));
  p.threads = static_cast<int>(state.range(1));
  p.prefilter = prefilter(state.range(2));
  if (state.range(3)) {
    p.uniqueness_ratio = kUniqueness;
    p.speckle_window = kSpeckleWindow;
    p.speckle_range = kSpeckleRange;
    p.lr_check = kLrCheck;
  }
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
  if (state.range(3)) {
    bm->setUniquenessRatio(kUniqueness);
    bm->setSpeckleWindowSize(kSpeckleWindow);
    bm->setSpeckleRange(16 * kSpeckleRange);
    bm->setDisp12MaxDiff(kLrCheck);
  }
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

// A real pair, where the postfilters have work: Middlebury's Aloe (1282x1110, disparities
// 32 .. 223), if ../shared/data is there (run from the repository root).
struct RealPair {
  cv::Mat left, right;
};
const RealPair& aloe() {
  static const RealPair pair = [] {
    const std::string dir = "../shared/data/stereo_gt/aloe/";
    if (!std::filesystem::exists(dir + "aloeL.jpg")) return RealPair{};
    return RealPair{cv::imread(dir + "aloeL.jpg", cv::IMREAD_GRAYSCALE),
                    cv::imread(dir + "aloeR.jpg", cv::IMREAD_GRAYSCALE)};
  }();
  return pair;
}

// args: threads. xsobel 9x9 with the postfilters, mxr then StereoBM in one benchmark pair.
void BM_mxr_block_match_aloe(benchmark::State& state) {
  if (aloe().left.empty()) return state.SkipWithError("../shared/data/stereo_gt/aloe is absent");
  mxr::stereo::BlockMatchParams p;
  p.num_disparities = 192;
  p.min_disparity = 32;
  p.prefilter = mxr::stereo::Prefilter::XSobel;
  p.uniqueness_ratio = kUniqueness;
  p.speckle_window = kSpeckleWindow;
  p.speckle_range = kSpeckleRange;
  p.lr_check = kLrCheck;
  p.threads = static_cast<int>(state.range(0));
  cv::setNumThreads(p.threads);
  mxr::stereo::BlockMatcher matcher(p);
  cv::Mat disparity;
  for (auto _ : state) {
    matcher.compute(aloe().left, aloe().right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  state.SetLabel("aloe xsobel 9x9 postfilters threads " + std::to_string(state.range(0)));
}

void BM_cv_StereoBM_aloe(benchmark::State& state) {
  if (aloe().left.empty()) return state.SkipWithError("../shared/data/stereo_gt/aloe is absent");
  cv::setNumThreads(static_cast<int>(state.range(0)));
  auto bm = cv::StereoBM::create(192, 9);
  bm->setMinDisparity(32);
  bm->setPreFilterType(cv::StereoBM::PREFILTER_XSOBEL);
  bm->setUniquenessRatio(kUniqueness);
  bm->setSpeckleWindowSize(kSpeckleWindow);
  bm->setSpeckleRange(16 * kSpeckleRange);
  bm->setDisp12MaxDiff(kLrCheck);
  cv::Mat disparity;
  for (auto _ : state) {
    bm->compute(aloe().left, aloe().right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  state.SetLabel("aloe xsobel 9x9 postfilters threads " + std::to_string(state.range(0)));
}

void matcher_args(benchmark::internal::Benchmark* b) {
  for (int postfilters : {0, 1})
    for (int prefilter : {0, 1})
      for (int block : {9, 15})
        for (int threads : {1, 2}) b->Args({block, threads, prefilter, postfilters});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

}  // namespace

BENCHMARK(BM_mxr_block_match)->Apply(matcher_args);
BENCHMARK(BM_cv_StereoBM)->Apply(matcher_args);
BENCHMARK(BM_mxr_block_match_aloe)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_cv_StereoBM_aloe)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_cv_StereoSGBM)->Args({5, 1})->Args({5, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_rectify_remap)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
