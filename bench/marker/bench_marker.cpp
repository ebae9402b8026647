// Marker detection at 640x480 with 1 and with 10 tags: marker.apriltag's detector (with the
// corner pose, and with the photometric refinement too) beside a bare libapriltag call, and
// marker.aruco's beside a bare cv::aruco::detectMarkers, over decimate 1 / 2 (AprilTag) and
// 1 / 2 threads; and the two searches on the photo the ArUco AR app loops.
// Time is wall clock; CPU is the whole process's CPU time per frame (all threads), which
// a machine shared with other work inflates far less than the wall clock.
// Counters: `found` (tags detected, so a fast run that finds nothing shows), `goal_ms`
// (issue 5: AprilTag <= 8 ms at decimate 2 on 2 threads, ArUco <= 5 ms) and `anchor_ms`
// (AprilTag 3's own demo: ~12.7 ms per VGA frame on one thread; thesis appendix A:
// ARToolKit 3..22 ms).
//
//   build-marker/bin/bench_marker --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <opencv2/calib3d.hpp>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/marker/apriltag_detector.hpp"
#include "nodes/marker/aruco_detector.hpp"
#include "nodes/marker/aruco_search.hpp"
#include "nodes/marker/pose_params.hpp"
#include "tests/marker/synth.hpp"

namespace {

using namespace mxr::marker;

const mxr::CameraModel kCamera = mxr::pinhole_camera(800, 800, 319.5, 239.5);

// 1 tag of 16 cm at 1 m (128 px), or 10 tags of 9 cm at 1.2 m (~60 px) in a 5 x 2 grid, on
// white paper (ArUco needs the quiet zone), blurred and noisy like a webcam frame; `shift`
// px to the right, with the noise of `seed`.
cv::Mat scene(int tags, bool aruco, double shift = 0, std::uint64_t seed = 1) {
  cv::Mat image(480, 640, CV_8UC1, cv::Scalar(245));
  for (int i = 0; i < tags; ++i) {
    cv::Matx33d r = synth::rotation_deg(10.0 * (i % 3) - 10, 8.0 * (i % 2), 15.0 * i);
    double size = tags == 1 ? 0.16 : 0.09;
    cv::Vec3d t = tags == 1 ? cv::Vec3d(0, 0, 1) : cv::Vec3d(-0.32 + 0.16 * (i % 5), -0.09 + 0.18 * (i / 5), 1.2);
    t[0] += shift * t[2] / kCamera.K(0, 0);
    int id = 3 + 17 * i;
    synth::draw(image, aruco ? synth::aruco(id, size, r, t, cv::aruco::DICT_6X6_250) : synth::apriltag(id, size, r, t),
                kCamera);
  }
  synth::degrade(image, 0.8, 2.0, seed);
  return image;
}

// marker.apriltag's defaults: decimate 2 with refine_edges.
AprilTagConfig refined_config() {
  AprilTagConfig c;
  c.decimate = 2;
  c.refine_edges = true;
  return c;
}

// Tag images by id, made on first use: refine_marker_poses' template_of (pass it by
// std::ref: a std::function would copy it).
struct AprilTagTemplates {
  explicit AprilTagTemplates(std::string family) : family(std::move(family)) {}
  std::string family;
  std::map<int, MarkerTemplate> by_id;
  const MarkerTemplate& operator()(int id) {
    auto [it, added] = by_id.try_emplace(id);
    if (added) it->second.image = apriltag_image(family, id, &it->second.black_lo, &it->second.black_hi);
    return it->second;
  }
};

void counters(benchmark::State& state, std::size_t found, double goal_ms) {
  state.counters["found"] = static_cast<double>(found);
  if (goal_ms > 0) state.counters["goal_ms"] = goal_ms;
}

// args: tags, decimate, threads
void BM_AprilTag_mxr(benchmark::State& state) {
  int tags = static_cast<int>(state.range(0));
  cv::Mat image = scene(tags, false);
  AprilTagConfig c;
  c.decimate = static_cast<double>(state.range(1));
  c.refine_edges = c.decimate > 1;  // decimation needs it to keep its corners
  c.threads = static_cast<int>(state.range(2));
  AprilTagDetector detector(c);
  TagSizes sizes(tags == 1 ? 0.16 : 0.09);
  mxr::Markers markers;
  for (auto _ : state) {
    detector.detect(image, markers);
    set_marker_poses(markers, sizes, kCamera);
    benchmark::DoNotOptimize(markers.data());
  }
  counters(state, markers.size(), c.decimate == 2 && c.threads == 2 ? 8.0 : 0.0);
  if (c.decimate == 2 && c.threads == 1) state.counters["anchor_ms"] = 12.7;  // the demo's defaults
}

// marker.apriltag's default: the corner pose refined photometrically over each tag.
// args: tags, threads (decimate 2)
void BM_AprilTag_mxr_refined(benchmark::State& state) {
  int tags = static_cast<int>(state.range(0));
  cv::Mat image = scene(tags, false);
  AprilTagConfig c = refined_config();
  c.threads = static_cast<int>(state.range(1));
  AprilTagDetector detector(c);
  TagSizes sizes(tags == 1 ? 0.16 : 0.09);
  AprilTagTemplates template_of{c.family};
  mxr::BandPool pool(c.threads);
  mxr::Markers markers;
  for (auto _ : state) {
    detector.detect(image, markers);
    set_marker_poses(markers, sizes, kCamera);
    refine_marker_poses(markers, image, sizes, kCamera, PoseRefineConfig{}, std::ref(template_of), pool);
    benchmark::DoNotOptimize(markers.data());
  }
  counters(state, markers.size(), c.threads == 2 ? 8.0 : 0.0);
}

// The photometric refinement alone, from the corner poses of the frame's tags: what
// refine_pose: photometric adds to detection. args: tags, threads
void BM_PoseRefine(benchmark::State& state) {
  int tags = static_cast<int>(state.range(0));
  cv::Mat image = scene(tags, false);
  AprilTagConfig c = refined_config();
  AprilTagDetector detector(c);
  TagSizes sizes(tags == 1 ? 0.16 : 0.09);
  AprilTagTemplates template_of{c.family};
  mxr::Markers detected, markers;
  detector.detect(image, detected);
  set_marker_poses(detected, sizes, kCamera);
  mxr::BandPool pool(static_cast<int>(state.range(1)));
  for (auto _ : state) {
    markers = detected;
    refine_marker_poses(markers, image, sizes, kCamera, PoseRefineConfig{}, std::ref(template_of), pool);
    benchmark::DoNotOptimize(markers.data());
  }
  counters(state, markers.size(), 0);
}

// The refinement frame after frame as the nodes run it, with the tags' RefineTracks, beside
// it without them (each frame refined afresh), in turn on every frame: 30 frames, each with
// its own noise, the tags moving `speed` tenths of a pixel a frame to the right (then back
// to the start: a jump). One thread. Counters: the medians over the frames of fresh_ms and
// tracked_ms, and of their ratio, and resumed, the share of tags that resumed their track.
// args: tags, speed
void BM_PoseRefineTracked(benchmark::State& state) {
  const int tags = static_cast<int>(state.range(0));
  const double speed = static_cast<double>(state.range(1)) / 10;
  AprilTagConfig c = refined_config();
  AprilTagDetector detector(c);
  TagSizes sizes(tags == 1 ? 0.16 : 0.09);
  AprilTagTemplates template_of{c.family};
  constexpr int kFrames = 30;
  std::vector<cv::Mat> images;
  std::vector<mxr::Markers> detected(kFrames);
  for (int f = 0; f < kFrames; ++f) {
    images.push_back(scene(tags, false, speed * f, static_cast<std::uint64_t>(f + 1)));
    detector.detect(images.back(), detected[f]);
    set_marker_poses(detected[f], sizes, kCamera);
  }
  mxr::BandPool pool(1);
  RefineTracks tracks;
  std::vector<double> fresh_ms, tracked_ms, ratio;
  std::size_t resumed = 0, refined = 0;
  const auto ms_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  };
  for (auto _ : state)
    for (int f = 0; f < kFrames; ++f) {
      mxr::Markers fresh = detected[f], tracked = detected[f];
      auto t0 = std::chrono::steady_clock::now();
      refine_marker_poses(fresh, images[f], sizes, kCamera, PoseRefineConfig{}, std::ref(template_of), pool);
      fresh_ms.push_back(ms_since(t0));
      t0 = std::chrono::steady_clock::now();
      refine_marker_poses(tracked, images[f], sizes, kCamera, PoseRefineConfig{}, std::ref(template_of), pool, &tracks);
      tracked_ms.push_back(ms_since(t0));
      ratio.push_back(tracked_ms.back() / fresh_ms.back());
      for (const auto& [id, track] : tracks) resumed += track.resumed();
      refined += tracks.size();
    }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  state.counters["fresh_ms"] = median(fresh_ms);
  state.counters["tracked_ms"] = median(tracked_ms);
  state.counters["ratio"] = median(ratio);
  state.counters["resumed"] = refined > 0 ? static_cast<double>(resumed) / static_cast<double>(refined) : 0;
  counters(state, detected[0].size(), 0);
}

// Pose jitter, what an AR user sees as a model trembling on a still marker: one tag held
// still for 300 frames, each with its own sensor noise (2 grey levels; blur 0.8 px), through
// marker.apriltag's defaults (decimate 2, refine_edges), corner pose, refined, and refined
// then smoothed (smooth: true, its defaults, frames 1/30 s apart). Counters: the spread of
// the 300 poses about their mean, rotation in deg and translation in mm (RMS of the 3-D
// deviation), and the refined / corner ratio. The time is the whole run.
// args: tilt (deg, about the camera's x axis), distance (cm; the 16 cm tag is 128 px at 1 m)
void BM_PoseJitter(benchmark::State& state) {
  const double tilt = static_cast<double>(state.range(0)), distance = state.range(1) / 100.0;
  constexpr int kFrames = 300;
  cv::Mat clean(480, 640, CV_8UC1, cv::Scalar(245));
  synth::draw(clean, synth::apriltag(3, 0.16, synth::rotation_deg(tilt, 0, 5), cv::Vec3d(0.01, -0.01, distance)),
              kCamera);
  synth::degrade(clean, 0.8, 0, 0);
  AprilTagDetector detector(AprilTagConfig{});
  TagSizes sizes(0.16);
  MarkerTemplate tag;
  tag.image = apriltag_image("tag36h11", 3, &tag.black_lo, &tag.black_hi);
  mxr::BandPool pool(1);
  // Deviations from the first frame's pose (rotation vectors, small), then about their mean.
  struct Spread {
    std::vector<cv::Vec3d> rotation, translation;
    mxr::Marker reference;
    void add(const mxr::Marker& m) {
      if (rotation.empty()) reference = m;
      cv::Vec3d w;
      cv::Rodrigues(m.rotation * reference.rotation.t(), w);
      rotation.push_back(w * (180 / CV_PI));
      translation.push_back(m.translation * 1000.0);
    }
    static double rms(const std::vector<cv::Vec3d>& v) {
      cv::Vec3d mean(0, 0, 0);
      for (const auto& x : v) mean += x / static_cast<double>(v.size());
      double sum = 0;
      for (const auto& x : v) sum += (x - mean).dot(x - mean);
      return std::sqrt(sum / static_cast<double>(v.size()));
    }
  };
  Spread corner, refined, smoothed;
  for (auto _ : state) {
    corner = refined = smoothed = Spread{};
    PoseSmoother smoother{OneEuroConfig{}};
    for (int frame = 0; frame < kFrames; ++frame) {
      cv::Mat image = clean.clone();
      synth::degrade(image, 0, 2.0, static_cast<std::uint64_t>(frame + 1));
      mxr::Markers markers;
      detector.detect(image, markers);
      set_marker_poses(markers, sizes, kCamera);
      if (markers.size() != 1) return state.SkipWithError("the still tag was not found in every frame");
      corner.add(markers[0]);
      refine_marker_poses(markers, image, sizes, kCamera, PoseRefineConfig{}, [&](int) -> const MarkerTemplate& { return tag; }, pool);
      refined.add(markers[0]);
      smoother.apply(markers[0], 0.16, frame * 33'333'333LL);  // at 30 fps
      smoothed.add(markers[0]);
    }
  }
  const double rc = Spread::rms(corner.rotation), rr = Spread::rms(refined.rotation);
  const double tc = Spread::rms(corner.translation), tr = Spread::rms(refined.translation);
  state.counters["rot_corner_deg"] = rc;
  state.counters["rot_refined_deg"] = rr;
  state.counters["t_corner_mm"] = tc;
  state.counters["t_refined_mm"] = tr;
  state.counters["rot_ratio"] = rr / rc;
  state.counters["t_ratio"] = tr / tc;
  state.counters["rot_smooth_deg"] = Spread::rms(smoothed.rotation);
  state.counters["t_smooth_mm"] = Spread::rms(smoothed.translation);
}

// The library alone, same settings: what the wrapper and the pose cost on top.
void BM_AprilTag_library(benchmark::State& state) {
  cv::Mat image = scene(static_cast<int>(state.range(0)), false);
  apriltag_family_t* tf = tag36h11_create();
  apriltag_detector_t* td = apriltag_detector_create();
  apriltag_detector_add_family(td, tf);
  td->quad_decimate = static_cast<float>(state.range(1));
  td->refine_edges = td->quad_decimate > 1;
  td->nthreads = static_cast<int>(state.range(2));
  image_u8_t im{image.cols, image.rows, static_cast<int32_t>(image.step[0]), image.data};
  std::size_t found = 0;
  for (auto _ : state) {
    zarray_t* detections = apriltag_detector_detect(td, &im);
    found = static_cast<std::size_t>(zarray_size(detections));
    apriltag_detections_destroy(detections);
  }
  counters(state, found, 0);
  apriltag_detector_destroy(td);
  tag36h11_destroy(tf);
}

// args: tags, threads (cv::setNumThreads: ArUco's candidate search runs in parallel_for)
void BM_Aruco_mxr(benchmark::State& state) {
  int tags = static_cast<int>(state.range(0));
  cv::Mat image = scene(tags, true);
  cv::setNumThreads(static_cast<int>(state.range(1)));
  ArucoConfig c;
  c.corner_refinement = "subpix";
  ArucoDetector detector(c);
  TagSizes sizes(tags == 1 ? 0.16 : 0.09);
  mxr::Markers markers;
  for (auto _ : state) {
    detector.detect(image, markers);
    set_marker_poses(markers, sizes, kCamera);
    benchmark::DoNotOptimize(markers.data());
  }
  counters(state, markers.size(), state.range(1) == 2 ? 5.0 : 0.0);
}

void BM_Aruco_opencv(benchmark::State& state) {
  cv::Mat image = scene(static_cast<int>(state.range(0)), true);
  cv::setNumThreads(static_cast<int>(state.range(1)));
  cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  for (auto _ : state) cv::aruco::detectMarkers(image, dict, corners, ids, params);
  counters(state, ids.size(), 0);
}

// graphs/eval/ar_basic_aruco.json's photo (OpenCV's ArUco tutorial: six markers on a
// cluttered desk, ~1700 contours over the three thresholds) with marker.aruco's default, no
// corner refinement, on one thread. arg: 0 mxr's ArucoSearch, 1 cv::aruco::detectMarkers.
// Run from the repository root, with ../shared/data.
void BM_ArucoPhoto(benchmark::State& state) {
  const cv::Mat gray = cv::imread("../shared/data/markers/aruco_photos/singlemarkersoriginal.jpg",
                                  cv::IMREAD_GRAYSCALE);
  if (gray.empty()) return state.SkipWithError("../shared/data/markers is absent");
  cv::setNumThreads(1);
  auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250);
  auto params = cv::aruco::DetectorParameters::create();
  ArucoSearch search(dict, params);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  for (auto _ : state) {
    if (state.range(0) == 0)
      search.detect(gray, corners, ids);
    else
      cv::aruco::detectMarkers(gray, dict, corners, ids, params);
  }
  counters(state, ids.size(), 0);
}

}  // namespace

BENCHMARK(BM_AprilTag_mxr)->ArgsProduct({{1, 10}, {1, 2}, {1, 2}})->ArgNames({"tags", "decimate", "threads"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_AprilTag_mxr_refined)->ArgsProduct({{1, 10}, {1, 2}})->ArgNames({"tags", "threads"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_PoseRefine)->ArgsProduct({{1, 10}, {1, 2}})->ArgNames({"tags", "threads"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_PoseRefineTracked)->ArgsProduct({{1, 10}, {0, 5, 30}})->ArgNames({"tags", "speed"})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PoseJitter)->ArgsProduct({{0, 30}, {100, 250}})->ArgNames({"tilt", "cm"})
    ->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AprilTag_library)->ArgsProduct({{1, 10}, {1, 2}, {1, 2}})->ArgNames({"tags", "decimate", "threads"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_Aruco_mxr)->ArgsProduct({{1, 10}, {1, 2}})->ArgNames({"tags", "threads"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_Aruco_opencv)->ArgsProduct({{1, 10}, {1, 2}})->ArgNames({"tags", "threads"})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_ArucoPhoto)->Arg(0)->Arg(1)->ArgName("opencv")
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

BENCHMARK_MAIN();
