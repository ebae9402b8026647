// mxr's semi-global matcher at VGA, 64 disparities, threads 1 and 2, beside
// cv::StereoSGBM (5 paths, MODE_SGBM) and cv::StereoSGBM MODE_HH (8 paths, as mxr).
// Part of bench_stereo:
//   build-stereo/bin/bench_stereo --benchmark_filter='sgm|SGBM' --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include "nodes/stereo/sgm.hpp"
#include "tests/stereo/synthetic.hpp"

namespace {

const mxr::test::StereoPair& pair() {
  static const mxr::test::StereoPair p =
      mxr::test::planes_with_patch({640, 480}, 20, 52, {240, 140, 180, 160});
  return p;
}

// args: threads
void BM_mxr_sgm(benchmark::State& state) {
  mxr::stereo::SgmParams p;
  p.num_disparities = 64;
  p.threads = static_cast<int>(state.range(0));
  mxr::stereo::SemiGlobalMatcher matcher(p);
  cv::Mat disparity;
  // The first frame faults in ~60 MB of cost volumes (hundreds of ms on this VM); a
  // stream pays that once, so time the frames after it.
  matcher.compute(pair().left, pair().right, disparity);
  for (auto _ : state) {
    matcher.compute(pair().left, pair().right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  state.SetLabel("census 9x7, 8 paths, threads " + std::to_string(state.range(0)));
}

// args: threads
void BM_cv_StereoSGBM_HH(benchmark::State& state) {
  cv::setNumThreads(static_cast<int>(state.range(0)));
  auto sgbm = cv::StereoSGBM::create(0, 64, 5, 8 * 25, 32 * 25, 1, 31, 10, 100, 2,
                                     cv::StereoSGBM::MODE_HH);
  cv::Mat disparity;
  sgbm->compute(pair().left, pair().right, disparity);  // the same warm-up
  for (auto _ : state) {
    sgbm->compute(pair().left, pair().right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  state.SetLabel("5x5, 8 paths, threads " + std::to_string(state.range(0)));
}

}  // namespace

BENCHMARK(BM_mxr_sgm)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_cv_StereoSGBM_HH)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
