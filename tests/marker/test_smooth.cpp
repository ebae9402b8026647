// The `smooth` pose filter (One Euro): a still tag under sensor noise trembles less; a tag
// moving fast lags it by a small part of one frame's motion; a tag seen again after a gap
// starts where it is; and the detector nodes apply it by the frames' capture times.
#include <doctest/doctest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

#include "nodes/marker/smooth.hpp"
#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::marker;

namespace {

constexpr double kSize = 0.16;            // m
constexpr mxr::Nanos kFrame = 33'333'333;  // 30 fps

// A pose: rotation about the camera's y axis by `yaw` rad, translation t.
mxr::Marker posed(double yaw, const cv::Vec3d& t) {
  mxr::Marker m;
  m.id = 7;
  m.has_pose = true;
  cv::Rodrigues(cv::Vec3d(0, yaw, 0), m.rotation);
  m.translation = t;
  return m;
}

// The pose seen with noise: 0.3 deg of rotation and 0.3 mm of translation per axis, about
// the tremble of corner poses of a 128 px tag at 1 m (bench_marker's BM_PoseJitter: 0.65 deg
// and 0.15 mm in all).
struct Noise {
  std::mt19937 rng{5};
  std::normal_distribution<double> angle{0, 0.3 * CV_PI / 180}, shift{0, 0.0003};
  mxr::Marker operator()(mxr::Marker m) {
    cv::Matx33d turn;
    cv::Rodrigues(cv::Vec3d(angle(rng), angle(rng), angle(rng)), turn);
    m.rotation = turn * m.rotation;
    m.translation += cv::Vec3d(shift(rng), shift(rng), shift(rng));
    return m;
  }
};

double rotation_deg(const mxr::Marker& a, const mxr::Marker& b) {
  return synth::rotation_error_deg(a.rotation, b.rotation);
}

// The spread of rotations about their mean (deg, RMS of the 3-D deviation), from their
// small rotation vectors against `reference`.
double spread_deg(const std::vector<cv::Matx33d>& rotations, const cv::Matx33d& reference) {
  std::vector<cv::Vec3d> w;
  cv::Vec3d mean(0, 0, 0);
  for (const cv::Matx33d& r : rotations) {
    cv::Vec3d v;
    cv::Rodrigues(r * reference.t(), v);
    w.push_back(v * (180 / CV_PI));
    mean += w.back() / static_cast<double>(rotations.size());
  }
  double sum = 0;
  for (const cv::Vec3d& v : w) sum += (v - mean).dot(v - mean);
  return std::sqrt(sum / static_cast<double>(w.size()));
}

double rms(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x * x;
  return std::sqrt(sum / static_cast<double>(v.size()));
}

}  // namespace

TEST_CASE("smooth: a still tag under noise trembles at least 2x less") {
  PoseSmoother smoother{OneEuroConfig{}};
  Noise noise;
  const mxr::Marker truth = posed(0.3, {0.05, -0.02, 1.0});
  std::vector<double> raw_rot, smooth_rot, raw_t, smooth_t;
  for (int f = 0; f < 300; ++f) {
    mxr::Marker seen = noise(truth), out = seen;
    smoother.apply(out, kSize, f * kFrame);
    if (f < 30) continue;  // the first second: the filter settles
    raw_rot.push_back(rotation_deg(seen, truth));
    smooth_rot.push_back(rotation_deg(out, truth));
    raw_t.push_back(cv::norm(seen.translation - truth.translation));
    smooth_t.push_back(cv::norm(out.translation - truth.translation));
  }
  MESSAGE("still tag, RMS error: rotation " << rms(raw_rot) << " -> " << rms(smooth_rot) << " deg, translation "
                                            << rms(raw_t) * 1000 << " -> " << rms(smooth_t) * 1000 << " mm");
  CHECK(rms(smooth_rot) * 2 < rms(raw_rot));
  CHECK(rms(smooth_t) * 2 < rms(raw_t));
}

TEST_CASE("smooth: a tag moving fast lags by a small part of one frame's motion") {
  PoseSmoother smoother{OneEuroConfig{}};
  Noise noise;
  // 1 m/s across (6 tag sizes a second) while turning at 2 rad/s: 33 mm and 3.8 deg a frame.
  const double speed = 1.0, turn = 2.0;
  std::vector<double> lag_t, lag_rot, raw_t, raw_rot;
  for (int f = 0; f < 60; ++f) {
    const double s = f * (kFrame * 1e-9);
    const mxr::Marker truth = posed(turn * s, {-0.5 + speed * s, 0, 1.2});
    mxr::Marker seen = noise(truth), out = seen;
    smoother.apply(out, kSize, f * kFrame);
    if (f < 15) continue;  // the speed estimate has its own low-pass (1 Hz)
    lag_t.push_back(cv::norm(out.translation - truth.translation));
    lag_rot.push_back(rotation_deg(out, truth));
    raw_t.push_back(cv::norm(seen.translation - truth.translation));
    raw_rot.push_back(rotation_deg(seen, truth));
  }
  const double frame_t = speed * kFrame * 1e-9, frame_rot = turn * kFrame * 1e-9 * 180 / CV_PI;
  MESSAGE("moving tag, RMS error: translation " << rms(raw_t) * 1000 << " -> " << rms(lag_t) * 1000
                                                << " mm (a frame's motion: " << frame_t * 1000 << " mm), rotation "
                                                << rms(raw_rot) << " -> " << rms(lag_rot) << " deg (a frame's: "
                                                << frame_rot << " deg)");
  // The rotation's error is mostly the noise itself (0.52 deg RMS, 0.14 of a frame's turn).
  CHECK(rms(lag_t) < 0.1 * frame_t);
  CHECK(rms(lag_rot) < 0.2 * frame_rot);
}

TEST_CASE("smooth: each id has its own filter; one lost for a while starts again where it is seen") {
  PoseSmoother smoother{OneEuroConfig{}};
  mxr::Marker a = posed(0, {0, 0, 1}), b = posed(0.5, {0.3, 0, 2});
  b.id = 8;
  for (int f = 0; f < 30; ++f) {
    mxr::Marker x = a, y = b;
    smoother.apply(x, kSize, f * kFrame);
    smoother.apply(y, kSize, f * kFrame);
    CHECK(cv::norm(x.translation - a.translation) < 1e-9);  // still and noiseless: exact
    CHECK(cv::norm(y.translation - b.translation) < 1e-9);
  }
  // Two seconds later, half a metre away and turned by 1 rad.
  mxr::Marker moved = posed(1.0, {0.5, 0, 1});
  mxr::Marker out = moved;
  smoother.apply(out, kSize, 90 * kFrame);
  CHECK(cv::norm(out.translation - moved.translation) == 0);
  CHECK(rotation_deg(out, moved) < 1e-6);
  // Lost for less than PoseSmoother::kLost: smoothed, so it lags the jump.
  mxr::Marker jumped = posed(0.5, {0.4, 0, 2});
  jumped.id = 8;
  out = jumped;
  smoother.apply(out, kSize, 29 * kFrame + PoseSmoother::kLost / 2);
  CHECK(cv::norm(out.translation - jumped.translation) > 0.001);
}

TEST_CASE("node: marker.apriltag with smooth on trembles less on a still tag, by capture time") {
  mxr::Registry registry;
  mxr::register_vision_types(registry.port_types());
  mxr::register_marker_nodes(registry);
  const mxr::CameraModel camera = mxr::pinhole_camera(800, 800, 319.5, 239.5);
  cv::Mat clean(480, 640, CV_8UC1, cv::Scalar(245));
  const cv::Matx33d r = synth::rotation_deg(0, 0, 5);
  synth::draw(clean, synth::apriltag(3, kSize, r, cv::Vec3d(0.01, -0.01, 1.0)), camera);
  synth::degrade(clean, 0.8, 0, 0);
  // The corner pose alone (refine_pose none) trembles most: 0.65 deg head-on at 1 m.
  const mxr::json params = {{"tag_size", kSize}, {"fx", 800},  {"fy", 800}, {"cx", 319.5},
                            {"cy", 239.5},       {"refine_pose", "none"}};
  mxr::json smoothed = params;
  smoothed["smooth"] = true;
  mxr::NodeRunner plain(registry, "marker.apriltag", params), smooth(registry, "marker.apriltag", smoothed);
  constexpr int kFrames = 90;
  for (int f = 0; f < kFrames; ++f) {
    cv::Mat image = clean.clone();
    synth::degrade(image, 0, 2.0, static_cast<std::uint64_t>(f + 1));
    plain.push("image", mxr::Packet::make<cv::Mat>(image, f, f * kFrame));
    smooth.push("image", mxr::Packet::make<cv::Mat>(image, f, f * kFrame));
  }
  plain.run();
  smooth.run();
  REQUIRE(plain.outputs("markers").size() == kFrames);
  REQUIRE(smooth.outputs("markers").size() == kFrames);
  std::vector<cv::Matx33d> a, b;
  for (int f = 30; f < kFrames; ++f) {
    const auto& p = plain.output<mxr::Markers>("markers", f);
    const auto& s = smooth.output<mxr::Markers>("markers", f);
    REQUIRE(p.size() == 1);
    REQUIRE(s.size() == 1);
    CHECK(s[0].corners == p[0].corners);  // the detection itself is untouched
    a.push_back(p[0].rotation);
    b.push_back(s[0].rotation);
  }
  const double plain_deg = spread_deg(a, r), smooth_deg = spread_deg(b, r);
  MESSAGE("apriltag node, still tag, rotation jitter: " << plain_deg << " deg plain, " << smooth_deg << " deg smooth");
  CHECK(smooth_deg * 2 < plain_deg);
}

