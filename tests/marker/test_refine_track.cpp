// Refinement tracks (pose_refine.hpp RefineTrack): a still or slowly moving tag resumes its
// last alignment and ends as close to the truth as a fresh refinement of the same frame;
// anything else starts afresh, bit for bit as without a track.
#include <doctest/doctest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "nodes/marker/apriltag_detector.hpp"
#include "nodes/marker/pose_params.hpp"
#include "nodes/marker/pose_refine.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::marker;

namespace {

const mxr::CameraModel kCamera = mxr::pinhole_camera(800, 800, 319.5, 239.5);

struct Frame {
  cv::Mat image;
  MarkerPose corner;  // the detected corners' pose
};

// Tag 3 (16 cm) at pose (r, t), blurred 0.8 px, with noise 2 grey levels of its own seed.
Frame frame(const cv::Matx33d& r, const cv::Vec3d& t, std::uint64_t seed) {
  Frame f{cv::Mat(480, 640, CV_8UC1, cv::Scalar(245)), {}};
  synth::draw(f.image, synth::apriltag(3, 0.16, r, t), kCamera);
  synth::degrade(f.image, 0.8, 2.0, seed);
  AprilTagDetector detector(AprilTagConfig{});
  mxr::Markers found;
  detector.detect(f.image, found);
  REQUIRE(found.size() == 1);
  f.corner = estimate_marker_pose(found[0].corners, 0.16, kCamera);
  return f;
}

MarkerTemplate tag3() {
  MarkerTemplate tag;
  tag.image = apriltag_image("tag36h11", 3, &tag.black_lo, &tag.black_hi);
  return tag;
}

double turn_deg(const MarkerPose& a, const MarkerPose& b) { return synth::rotation_error_deg(a.rotation, b.rotation); }
double shift_mm(const MarkerPose& a, const MarkerPose& b) { return 1000 * cv::norm(a.translation - b.translation); }

}  // namespace

TEST_CASE("a still tag resumes its alignment, as accurate as a fresh one in every frame") {
  const MarkerTemplate tag = tag3();
  for (double tilt : {0.0, 35.0}) {
    CAPTURE(tilt);
    const cv::Matx33d r = synth::rotation_deg(tilt, 0, 5);
    const cv::Vec3d t(0.01, -0.01, 1.0);
    RefineTrack track;
    double worst_turn = 0, worst_shift = 0;
    double fresh_r2 = 0, tracked_r2 = 0, fresh_t2 = 0, tracked_t2 = 0;  // squared errors from the truth
    int resumed = 0;
    constexpr int kFrames = 30;
    for (int i = 0; i < kFrames; ++i) {
      const Frame f = frame(r, t, 100 + i);
      RefineFallback why_fresh, why_tracked;
      const MarkerPose fresh = refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, {}, &why_fresh);
      const MarkerPose tracked = refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, {}, &why_tracked, &track);
      REQUIRE(why_fresh == RefineFallback::None);
      REQUIRE(why_tracked == RefineFallback::None);
      resumed += track.resumed();
      worst_turn = std::max(worst_turn, turn_deg(fresh, tracked));
      worst_shift = std::max(worst_shift, shift_mm(fresh, tracked));
      fresh_r2 += std::pow(synth::rotation_error_deg(fresh.rotation, r), 2);
      tracked_r2 += std::pow(synth::rotation_error_deg(tracked.rotation, r), 2);
      fresh_t2 += std::pow(1000 * cv::norm(fresh.translation - t), 2);
      tracked_t2 += std::pow(1000 * cv::norm(tracked.translation - t), 2);
    }
    const double fresh_r = std::sqrt(fresh_r2 / kFrames), tracked_r = std::sqrt(tracked_r2 / kFrames);
    const double fresh_t = std::sqrt(fresh_t2 / kFrames), tracked_t = std::sqrt(tracked_t2 / kFrames);
    MESSAGE("tilt " << tilt << " deg, " << kFrames << " noisy frames: RMS error from the truth fresh " << fresh_r
                    << " deg, " << fresh_t << " mm; tracked " << tracked_r << " deg, " << tracked_t
                    << " mm; tracked vs fresh at most " << worst_turn << " deg, " << worst_shift << " mm");
    CHECK(resumed == kFrames - 1);  // every frame after the first
    // Resumed, the alignment keeps the samples of the frame that built them, so its optimum
    // differs from a fresh one's within the noise, no more.
    CHECK(tracked_r < 1.2 * fresh_r + 0.002);
    CHECK(tracked_t < 1.2 * fresh_t + 0.002);
    CHECK(worst_turn < 0.05);
    CHECK(worst_shift < 0.05);
  }
}

TEST_CASE("a track follows a moving tag: resumed until it has moved max_shift, afresh after a jump") {
  const MarkerTemplate tag = tag3();
  RefineTrack track;
  cv::Vec3d t(-0.05, 0.0, 1.0);
  const cv::Matx33d r = synth::rotation_deg(20, -10, 5);
  // 0.4 px a frame (800 px per metre at 1 m): the samples built at frame 0 serve until the
  // tag has moved 2 px (max_shift), at frame 5; then a jump of 40 px at frame 8.
  const bool resumes[12] = {false, true, true, true, true, false, true, true, false, true, true, true};
  for (int i = 0; i < 12; ++i) {
    CAPTURE(i);
    t[0] += i == 8 ? 0.05 : 0.0005;
    const Frame f = frame(r, t, 200 + i);
    const MarkerPose fresh = refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner);
    const MarkerPose tracked = refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, {}, nullptr, &track);
    CHECK(track.resumed() == resumes[i]);
    CHECK(turn_deg(fresh, tracked) < 0.05);
    CHECK(shift_mm(fresh, tracked) < 0.05);
    CHECK(synth::rotation_error_deg(tracked.rotation, r) < 0.5);
  }
}

TEST_CASE("a track starts afresh, as if there were none, for another size, camera or template") {
  const MarkerTemplate tag = tag3();
  const Frame f = frame(synth::rotation_deg(15, 10, 5), cv::Vec3d(0, 0, 1.0), 7);
  const mxr::CameraModel other = mxr::pinhole_camera(801, 801, 319.5, 239.5);
  MarkerTemplate tag4;
  tag4.image = apriltag_image("tag36h11", 4, &tag4.black_lo, &tag4.black_hi);
  RefineTrack track;
  refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, {}, nullptr, &track);
  const auto same = [](const MarkerPose& a, const MarkerPose& b) {
    return a.rotation == b.rotation && a.translation == b.translation;
  };
  SUBCASE("size") {
    const MarkerPose start = estimate_marker_pose(project_marker(0.16, f.corner.rotation, f.corner.translation, kCamera), 0.161, kCamera);
    const MarkerPose tracked = refine_marker_pose(f.image, tag, 0.161, kCamera, start, {}, nullptr, &track);
    CHECK_FALSE(track.resumed());
    CHECK(same(tracked, refine_marker_pose(f.image, tag, 0.161, kCamera, start)));
  }
  SUBCASE("camera") {
    const MarkerPose tracked = refine_marker_pose(f.image, tag, 0.16, other, f.corner, {}, nullptr, &track);
    CHECK_FALSE(track.resumed());
    CHECK(same(tracked, refine_marker_pose(f.image, tag, 0.16, other, f.corner)));
  }
  SUBCASE("template") {
    refine_marker_pose(f.image, tag4, 0.16, kCamera, f.corner, {}, nullptr, &track);
    CHECK_FALSE(track.resumed());
  }
  SUBCASE("blur") {
    const PoseRefineConfig blurrier{.blur = 1.2};
    const MarkerPose tracked = refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, blurrier, nullptr, &track);
    CHECK_FALSE(track.resumed());
    CHECK(same(tracked, refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, blurrier)));
  }
  SUBCASE("the same again resumes") {
    refine_marker_pose(f.image, tag, 0.16, kCamera, f.corner, {}, nullptr, &track);
    CHECK(track.resumed());
  }
}

TEST_CASE("refine_marker_poses keeps a track per id seen once, and none for an id seen twice") {
  const MarkerTemplate tag = tag3();
  const Frame f = frame(synth::rotation_deg(10, 0, 5), cv::Vec3d(0, 0, 1.0), 9);
  mxr::Marker m;
  m.id = 3;
  m.has_pose = true;
  m.rotation = f.corner.rotation;
  m.translation = f.corner.translation;
  m.corners = project_marker(0.16, f.corner.rotation, f.corner.translation, kCamera);
  TagSizes sizes(0.16);
  mxr::BandPool pool(2);
  RefineTracks tracks;
  const auto refine = [&](mxr::Markers markers) {
    refine_marker_poses(markers, f.image, sizes, kCamera, {}, [&](int) -> const MarkerTemplate& { return tag; }, pool,
                        &tracks);
    return markers;
  };
  refine({m});
  REQUIRE(tracks.count(3) == 1);
  refine({m});
  CHECK(tracks.at(3).resumed());
  mxr::Marker twin = m;  // the same id twice: no track is trusted
  refine({m, twin});
  CHECK(tracks.count(3) == 0);
  refine({m});
  CHECK_FALSE(tracks.at(3).resumed());
  refine({});  // gone from view: its track goes too
  CHECK(tracks.empty());
}
