// 2D and 3D body extractors at 160x120, 320x240 and 640x480, single thread, beside the
// plain OpenCV chain. Thesis Table 5.1 (VGA): find bounding shape 461.6 ms, find 3D point
// coordinates (GPU) 0.003 ms; printed as the `thesis_ms` counter.
//
//   build-extract/bin/bench_body --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/body/bounding.hpp"
#include "nodes/body/sphere.hpp"

namespace {

cv::Size size_of(const benchmark::State& state) {
  return {static_cast<int>(state.range(0)), static_cast<int>(state.range(1))};
}

// A hand-like mask: one large blob with a ragged edge, plus salt noise (what an
// extractor leaves before conditioning).
cv::Mat hand_mask(cv::Size size) {
  cv::setNumThreads(1);
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  const cv::Point c(size.width / 2, size.height / 2);
  cv::ellipse(m, c, cv::Size(size.width / 8, size.height / 5), 20, 0, 360, cv::Scalar(255), cv::FILLED);
  for (int i = 0; i < 5; ++i)
    cv::ellipse(m, c + cv::Point((i - 2) * size.width / 40, -size.height / 5),
                cv::Size(size.width / 100 + 1, size.height / 8), 0, 0, 360, cv::Scalar(255), cv::FILLED);
  cv::Mat noise(size, CV_8UC1);
  cv::RNG rng(2);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 1000);
  m.setTo(255, noise < 3);
  return m;
}

void thesis(benchmark::State& state, double vga_ms) {
  if (state.range(0) == 640) state.counters["thesis_ms"] = vga_ms;
}

#define SIZES ->Args({160, 120})->Args({320, 240})->Args({640, 480})->Unit(benchmark::kMillisecond)

void BM_BoundingBox_contours_mxr(benchmark::State& state) {
  const cv::Mat mask = hand_mask(size_of(state));
  mxr::BlobScratch scratch;
  mxr::Blobs2d blobs;
  for (auto _ : state) {
    mxr::find_blobs(mask, {}, scratch, blobs);
    benchmark::DoNotOptimize(blobs.data());
  }
  thesis(state, 461.634);
}
BENCHMARK(BM_BoundingBox_contours_mxr) SIZES;

void BM_BoundingBox_canny_mxr(benchmark::State& state) {
  const cv::Mat mask = hand_mask(size_of(state));
  mxr::BlobOptions o;
  o.method = mxr::BlobMethod::Canny;
  mxr::BlobScratch scratch;
  mxr::Blobs2d blobs;
  for (auto _ : state) {
    mxr::find_blobs(mask, o, scratch, blobs);
    benchmark::DoNotOptimize(blobs.data());
  }
  thesis(state, 461.634);
}
BENCHMARK(BM_BoundingBox_canny_mxr) SIZES;

void BM_BoundingEllipse_mxr(benchmark::State& state) {
  const cv::Mat mask = hand_mask(size_of(state));
  mxr::BlobOptions o;
  o.shape = mxr::BlobShape::Ellipse;
  mxr::BlobScratch scratch;
  mxr::Blobs2d blobs;
  for (auto _ : state) {
    mxr::find_blobs(mask, o, scratch, blobs);
    benchmark::DoNotOptimize(blobs.data());
  }
}
BENCHMARK(BM_BoundingEllipse_mxr) SIZES;

// The plain chain: findContours, the largest by contourArea, boundingRect.
void BM_BoundingBox_opencv(benchmark::State& state) {
  const cv::Mat mask = hand_mask(size_of(state));
  std::vector<std::vector<cv::Point>> contours;
  for (auto _ : state) {
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    double best = -1;
    cv::Rect box;
    for (const auto& c : contours) {
      const double a = cv::contourArea(c);
      if (a > best) {
        best = a;
        box = cv::boundingRect(c);
      }
    }
    benchmark::DoNotOptimize(box);
  }
}
BENCHMARK(BM_BoundingBox_opencv) SIZES;

// Bounding sphere: median of the valid disparities in the centred half of the bbox.
void BM_BoundingSphere_mxr(benchmark::State& state) {
  const cv::Size size = size_of(state);
  const cv::Mat mask = hand_mask(size);
  const mxr::Blobs2d blobs = mxr::find_blobs(mask, {});
  cv::Mat disparity(size, CV_32FC1);
  cv::RNG rng(4);
  rng.fill(disparity, cv::RNG::UNIFORM, 10.f, 40.f);
  disparity.setTo(std::numeric_limits<float>::quiet_NaN(), mask == 0);
  const mxr::CameraModel cam = mxr::pinhole_camera(size.width * 0.8, size.width * 0.8, size.width / 2.0, size.height / 2.0);
  std::vector<float> scratch;
  mxr::Spheres3d spheres;
  mxr::bounding_spheres(blobs, disparity, cam, 0.1, {}, scratch, spheres);  // warm the scratch
  for (auto _ : state) {
    mxr::bounding_spheres(blobs, disparity, cam, 0.1, {}, scratch, spheres);
    benchmark::DoNotOptimize(spheres.data());
  }
  state.counters["bbox_px"] = blobs.empty() ? 0 : blobs[0].bbox.area();
  thesis(state, 3.153e-3);
}
BENCHMARK(BM_BoundingSphere_mxr) SIZES;

// The thesis way: one disparity read at the bbox centre (no robustness).
void BM_BoundingSphere_single_pixel(benchmark::State& state) {
  const cv::Size size = size_of(state);
  const mxr::Blobs2d blobs = mxr::find_blobs(hand_mask(size), {});
  cv::Mat disparity(size, CV_32FC1, cv::Scalar(25));
  for (auto _ : state) {
    const cv::Point c(blobs[0].bbox.x + blobs[0].bbox.width / 2, blobs[0].bbox.y + blobs[0].bbox.height / 2);
    const double z = size.width * 0.8 * 0.1 / disparity.at<float>(c);
    benchmark::DoNotOptimize(z);
  }
}
BENCHMARK(BM_BoundingSphere_single_pixel) SIZES;

}  // namespace

BENCHMARK_MAIN();
