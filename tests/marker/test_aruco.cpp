// marker.aruco: synthetic DICT_6X6_250 markers, the OpenCV tutorial photo against its
// reference corners, and the same pose convention as marker.apriltag.
#include <doctest/doctest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "nodes/marker/apriltag_detector.hpp"
#include "nodes/marker/aruco_detector.hpp"
#include "nodes/marker/pose.hpp"
#include "nodes/marker/pose_refine.hpp"
#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"
#include "tests/marker/reference.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::marker;

namespace {

const mxr::CameraModel kCamera = mxr::pinhole_camera(800, 800, 319.5, 239.5);
const std::string kData = "../shared/data/markers/aruco_photos/";

mxr::Registry marker_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_marker_nodes(r);
  return r;
}

}  // namespace

// ArUco wants a white quiet zone (aruco_node.hpp): the markers sit on white paper.
cv::Mat paper() { return cv::Mat(480, 640, CV_8UC1, cv::Scalar(245)); }

TEST_CASE("rendered ArUco markers decode to their id, corners in marker order") {
  ArucoConfig config;
  config.corner_refinement = "subpix";
  ArucoDetector detector(config);
  for (int id : {0, 23, 124, 249}) {
    CAPTURE(id);
    cv::Mat image = paper();
    cv::Matx33d r = synth::rotation_deg(20, -25, id * 1.3);
    cv::Vec3d t(-0.03, 0.02, 0.8);
    synth::draw(image, synth::aruco(id, 0.1, r, t, cv::aruco::DICT_6X6_250), kCamera);
    synth::degrade(image, 0.8, 2.0, static_cast<std::uint64_t>(id));
    mxr::Markers found;
    detector.detect(image, found);
    REQUIRE(found.size() == 1);
    CHECK(found[0].id == id);
    CHECK(found[0].family == "DICT_6X6_250");
    auto truth = project_marker(0.1, r, t, kCamera);
    for (int c = 0; c < 4; ++c) CHECK(cv::norm(found[0].corners[c] - truth[c]) < 0.3);
    MarkerPose p = estimate_marker_pose(found[0].corners, 0.1, kCamera);
    CHECK(cv::norm(p.translation - t) < 0.005 * 0.8);
    CHECK(synth::rotation_error_deg(p.rotation, r) < 1.0);
  }
}

TEST_CASE("ArUco and AprilTag give the same pose for the same placement") {
  // A tag36h11 tag through both detectors (ArUco's DICT_APRILTAG_36h11): same frame, same
  // corner order.
  mxr::Registry registry = marker_registry();
  cv::Matx33d r = synth::rotation_deg(35, 10, 70);
  cv::Vec3d t(0.04, -0.02, 0.7);
  cv::Mat image = paper();
  synth::draw(image, synth::apriltag(11, 0.12, r, t), kCamera);
  synth::degrade(image, 0.6, 1.0, 9);
  mxr::json pose = {{"tag_size", 0.12}, {"fx", 800}, {"fy", 800}, {"cx", 319.5}, {"cy", 239.5}};
  mxr::json aruco_params = pose, april_params = pose;
  aruco_params["dictionary"] = "DICT_APRILTAG_36h11";
  aruco_params["corner_refinement"] = "subpix";
  april_params["refine_edges"] = true;
  mxr::NodeRunner aruco(registry, "marker.aruco", aruco_params);
  mxr::NodeRunner april(registry, "marker.apriltag", april_params);
  for (auto* n : {&aruco, &april}) {
    n->push("image", mxr::Packet::make<cv::Mat>(image, 1, 1));
    n->run();
  }
  const auto& a = aruco.output<mxr::Markers>("markers", 0);
  const auto& b = april.output<mxr::Markers>("markers", 0);
  REQUIRE(a.size() == 1);
  REQUIRE(b.size() == 1);
  CHECK(a[0].id == 11);
  CHECK(b[0].id == 11);
  CHECK(a[0].hamming == -1);
  for (int c = 0; c < 4; ++c) CHECK(cv::norm(a[0].corners[c] - b[0].corners[c]) < 0.5);
  CHECK(cv::norm(a[0].centre - b[0].centre) < 0.5);
  REQUIRE(a[0].has_pose);
  REQUIRE(b[0].has_pose);
  CHECK(synth::rotation_error_deg(a[0].rotation, r) < 1.0);
  CHECK(synth::rotation_error_deg(a[0].rotation, b[0].rotation) < 1.0);
  CHECK(cv::norm(a[0].translation - b[0].translation) < 0.002);
}

TEST_CASE("OpenCV's AprilTag dictionaries are the family's tags turned by 180 degrees") {
  // Why marker.aruco turns their corners: checked for each family both libraries have.
  const std::pair<int, const char*> pairs[] = {{cv::aruco::DICT_APRILTAG_16h5, "tag16h5"},
                                               {cv::aruco::DICT_APRILTAG_25h9, "tag25h9"},
                                               {cv::aruco::DICT_APRILTAG_36h10, "tag36h10"},
                                               {cv::aruco::DICT_APRILTAG_36h11, "tag36h11"}};
  for (const auto& [dict, name] : pairs)
    for (int id : {0, 3, 17}) {
      const char* family = name;  // not a structured binding: CAPTURE's lambda takes it
      CAPTURE(family);
      CAPTURE(id);
      cv::Ptr<cv::aruco::Dictionary> d = cv::aruco::getPredefinedDictionary(dict);
      cv::Mat ours, theirs, turned;
      double lo = 0, hi = 0;
      ours = apriltag_image(family, id, &lo, &hi);
      int n = static_cast<int>(hi - lo);
      cv::aruco::drawMarker(d, id, n, theirs, 1);
      cv::rotate(ours(cv::Rect(int(lo), int(lo), n, n)), turned, cv::ROTATE_180);
      CHECK(cv::norm(theirs, turned, cv::NORM_INF) == 0);
    }
}

TEST_CASE("the OpenCV tutorial photo: all 6 reference markers within 1 px, no others") {
  cv::Mat image = cv::imread(kData + "singlemarkersoriginal.jpg");
  std::vector<reference::Detection> ref = reference::read(kData + "singlemarkersoriginal.txt");
  if (image.empty() || ref.empty()) {
    MESSAGE("skipped: " << kData << "singlemarkersoriginal.jpg/.txt absent");
    return;
  }
  REQUIRE(ref.size() == 6);
  // The reference corners are whole pixels; OpenCV's test accepts 1 px per coordinate. ArUco's
  // corner order and pixel convention are already the marker's, so they compare as they are.
  // Defaults (no refinement) reproduce them; subpix moves corners off the whole pixels.
  for (std::string refinement : {"none", "subpix"}) {
    CAPTURE(refinement);
    mxr::Registry registry = marker_registry();
    mxr::NodeRunner node(registry, "marker.aruco",
                         {{"corner_refinement", refinement}, {"tag_size", 0.05}, {"camera", kData + "tutorial_camera_params.yml"}});
    node.push("image", mxr::Packet::make<cv::Mat>(image, 1, 1));
    node.run();
    const mxr::Markers& found = node.output<mxr::Markers>("markers", 0);
    reference::Match m = reference::match(ref, found, refinement == "none" ? 1.0 : 1.5, reference::Metric::PerAxis);
    CHECK(m.matched == 6);
    CHECK(m.unmatched_found == 0);
    for (const mxr::Marker& marker : found) {
      CHECK(marker.has_pose);
      CHECK(marker.reprojection_error < 1.0);
      CHECK(marker.translation[2] > 0);
    }
    MESSAGE("ArUco tutorial photo, " << refinement << ": " << m.matched << "/6 matched, worst corner "
                                     << m.max_corner << " px per axis, " << m.unmatched_found << " others");
  }
}

TEST_CASE("the tutorial photo: the same markers from grey or BGR, on 1 or 2 refinement threads") {
  cv::Mat image = cv::imread(kData + "singlemarkersoriginal.jpg"), grey;
  if (image.empty()) {
    MESSAGE("skipped: " << kData << "singlemarkersoriginal.jpg absent");
    return;
  }
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  mxr::Registry registry = marker_registry();
  const auto markers = [&](const cv::Mat& input, int threads) {
    mxr::NodeRunner node(registry, "marker.aruco",
                         {{"tag_size", 0.05}, {"camera", kData + "tutorial_camera_params.yml"}, {"threads", threads}});
    node.push("image", mxr::Packet::make<cv::Mat>(input, 1, 1));
    node.run();
    return node.output<mxr::Markers>("markers", 0);
  };
  const mxr::Markers reference = markers(image, 1);
  REQUIRE(reference.size() == 6);
  for (const auto& run : {std::pair{image, 2}, std::pair{grey, 1}}) {
    const int channels = run.first.channels(), threads = run.second;
    CAPTURE(channels);
    CAPTURE(threads);
    const mxr::Markers found = markers(run.first, threads);
    REQUIRE(found.size() == reference.size());
    for (std::size_t i = 0; i < found.size(); ++i) {
      CHECK(found[i].id == reference[i].id);
      CHECK(found[i].corners == reference[i].corners);
      CHECK(found[i].rotation == reference[i].rotation);
      CHECK(found[i].translation == reference[i].translation);
    }
  }
}

TEST_CASE("marker.aruco: unknown dictionary or refinement is a load error") {
  mxr::Registry registry = marker_registry();
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "marker.aruco", {{"dictionary", "DICT_9X9_1"}}),
                       doctest::Contains("DICT_6X6_250"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "marker.aruco", {{"corner_refinement", "magic"}}),
                       doctest::Contains("subpix"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "marker.aruco", {{"tag_size", 0.05}}),
                       doctest::Contains("no intrinsics"), mxr::Error);
}

TEST_CASE("ArUco poses refined photometrically: head-on rotation well under IPPE's, both dictionary kinds") {
  // DICT_APRILTAG_36h11 checks the template's 180-degree turn: a template the wrong way
  // round would pull the pose away or be refused (the start pose returned unchanged, so
  // not better than IPPE).
  for (int dict : {cv::aruco::DICT_6X6_250, cv::aruco::DICT_APRILTAG_36h11}) {
    ArucoConfig config;
    config.dictionary = dict == cv::aruco::DICT_6X6_250 ? "DICT_6X6_250" : "DICT_APRILTAG_36h11";
    config.corner_refinement = "subpix";
    ArucoDetector detector(config);
    double worst_ippe = 0, worst_refined = 0;
    for (int k = 0; k < 6; ++k) {
      CAPTURE(config.dictionary);
      CAPTURE(k);
      const int id = 5 + 7 * k;
      const cv::Matx33d r = synth::rotation_deg(k % 2 ? 4 : -4, 3, 30.0 * k);
      const cv::Vec3d t(0.02 * (k - 2.5), 0.01, 2.5);  // 16 cm at 2.5 m: 51 px
      cv::Mat image = paper();
      // The family's own tag image: marker.aruco reports it in the AprilTag convention.
      synth::draw(image,
                  dict == cv::aruco::DICT_6X6_250 ? synth::aruco(id, 0.16, r, t, dict)
                                                  : synth::apriltag(id, 0.16, r, t),
                  kCamera);
      synth::degrade(image, 0.8, 2.0, static_cast<std::uint64_t>(50 + k));
      mxr::Markers found;
      detector.detect(image, found);
      REQUIRE(found.size() == 1);
      REQUIRE(found[0].id == id);
      const MarkerPose start = estimate_marker_pose(found[0].corners, 0.16, kCamera);
      const MarkerPose refined =
          refine_marker_pose(image, detector.marker_template(id), 0.16, kCamera, start);
      worst_ippe = std::max(worst_ippe, synth::rotation_error_deg(start.rotation, r));
      worst_refined = std::max(worst_refined, synth::rotation_error_deg(refined.rotation, r));
      CHECK(cv::norm(refined.translation - t) < 0.001 * 2.5);
    }
    MESSAGE(config.dictionary << " head-on rotation error, worst of 6: IPPE " << worst_ippe
                              << " deg, refined " << worst_refined << " deg");
    CHECK(worst_refined <= 0.5);
    CHECK(worst_refined < worst_ippe);
  }
}
