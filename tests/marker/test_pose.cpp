// Pose from four corners (nodes/marker/pose.hpp): round trips through the forward model,
// the marker frame convention, and the choice between IPPE's two solutions.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "nodes/marker/pose.hpp"
#include "runtime/error.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::marker;

namespace {
const mxr::CameraModel kCamera = mxr::pinhole_camera(800, 800, 319.5, 239.5);
}

TEST_CASE("a marker seen head-on and upright has rotation = identity") {
  cv::Vec3d t(0, 0, 1);
  auto corners = project_marker(0.16, cv::Matx33d::eye(), t, kCamera);
  // Marker order: top-left, top-right, bottom-right, bottom-left in the image.
  CHECK(corners[0].x < corners[1].x);
  CHECK(corners[0].y < corners[3].y);
  CHECK(corners[2].x == doctest::Approx(319.5 + 64));
  CHECK(corners[2].y == doctest::Approx(239.5 + 64));
  MarkerPose p = estimate_marker_pose(corners, 0.16, kCamera);
  CHECK(synth::rotation_error_deg(p.rotation, cv::Matx33d::eye()) < 1e-6);
  CHECK(cv::norm(p.translation - t) < 1e-9);
  CHECK(p.reprojection_error < 1e-6);
}

TEST_CASE("z points into the marker, away from the camera") {
  // Whichever way it is tilted, the marker's +z axis points away from the camera.
  for (double roll : {-40.0, -10.0, 10.0, 40.0}) {
    cv::Matx33d r = synth::rotation_deg(roll, 15, 5);
    auto corners = project_marker(0.1, r, cv::Vec3d(0.05, -0.02, 0.8), kCamera);
    MarkerPose p = estimate_marker_pose(corners, 0.1, kCamera);
    cv::Vec3d z_axis(p.rotation(0, 2), p.rotation(1, 2), p.rotation(2, 2));
    CHECK(z_axis.dot(p.translation) > 0);
    CHECK(synth::rotation_error_deg(p.rotation, r) < 1e-3);  // corners are floats
  }
}

TEST_CASE("pose round trip: pose -> corners -> pose over distances and tilts") {
  for (double dist : {0.3, 1.0, 3.0})
    for (double roll : {0.0, 25.0, -50.0})
      for (double yaw : {0.0, 90.0, 200.0}) {
        CAPTURE(dist);
        CAPTURE(roll);
        CAPTURE(yaw);
        cv::Matx33d r = synth::rotation_deg(roll, -0.4 * roll, yaw);
        cv::Vec3d t(0.03 * dist, 0.02 * dist, dist);
        auto corners = project_marker(0.16, r, t, kCamera);
        MarkerPose p = estimate_marker_pose(corners, 0.16, kCamera);
        CHECK(synth::rotation_error_deg(p.rotation, r) < 2e-3);  // head-on poses are the touchiest
        CHECK(cv::norm(p.translation - t) < 1e-6 * dist);  // corners are floats
      }
}

TEST_CASE("the lower-error IPPE solution is kept, not the mirrored one") {
  // At 45 deg the two IPPE solutions differ by ~90 deg; only one explains the corners.
  cv::Matx33d r = synth::rotation_deg(45, 0, 0);
  cv::Vec3d t(0.0, 0.0, 0.5);
  std::array<cv::Point2f, 4> corners = project_marker(0.1, r, t, kCamera);
  corners[1].x += 0.05f;  // a little noise must not flip the choice
  MarkerPose p = estimate_marker_pose(corners, 0.1, kCamera);
  CHECK(synth::rotation_error_deg(p.rotation, r) < 0.5);
  CHECK(p.reprojection_error < 0.05);
}

TEST_CASE("distortion is part of the model: round trip through k1, k2, p1, p2") {
  mxr::CameraModel cam = mxr::pinhole_camera(628.158, 628.156, 324.099, 260.908, {},
                                         {0.0995485, -0.206384, 0.00754589, 0.00336531, 0});
  cv::Matx33d r = synth::rotation_deg(20, 30, 10);
  cv::Vec3d t(0.12, 0.08, 0.6);  // off-centre, where distortion matters
  auto corners = project_marker(0.05, r, t, cam);
  MarkerPose p = estimate_marker_pose(corners, 0.05, cam);
  CHECK(synth::rotation_error_deg(p.rotation, r) < 1e-3);
  CHECK(cv::norm(p.translation - t) < 1e-6);
  // Ignoring distortion must do measurably worse (so the test can fail).
  mxr::CameraModel pinhole = mxr::pinhole_camera(628.158, 628.156, 324.099, 260.908);
  MarkerPose q = estimate_marker_pose(corners, 0.05, pinhole);
  CHECK(cv::norm(q.translation - t) > 1e-3);
}

TEST_CASE("degenerate corners give no pose, not an exception") {
  std::array<cv::Point2f, 4> line{cv::Point2f(10, 10), cv::Point2f(20, 10), cv::Point2f(30, 10),
                                  cv::Point2f(40, 10)};
  MarkerPose p = estimate_marker_pose(line, 0.1, kCamera);
  CHECK_FALSE(std::isfinite(p.reprojection_error));
}

TEST_CASE("camera files: OpenCV calibration output, stereo_calib's M1 / D1, and a missing key") {
  const std::string dir = "../shared/data/stereo_calib_chessboard/";
  if (!std::filesystem::exists(dir + "left_intrinsics.yml") || !std::filesystem::exists(dir + "intrinsics.yml")) {
    MESSAGE("skipped: " << dir << " absent");
    return;
  }
  mxr::CameraModel left = mxr::read_camera_file(dir + "left_intrinsics.yml");
  CHECK(left.K(0, 0) == doctest::Approx(535.91573396163199));
  CHECK(left.K(1, 2) == doctest::Approx(235.57082909788173));
  CHECK(left.D.cols == 5);
  mxr::CameraModel m1 = mxr::read_camera_file(dir + "intrinsics.yml");
  CHECK(m1.valid());
  CHECK(m1.K(2, 2) == 1);
  CHECK_THROWS_WITH_AS(mxr::read_camera_file(dir + "calibration.yml"), doctest::Contains("holds none of"), mxr::Error);
}

TEST_CASE("hostile camera files are errors naming the file and the key") {
  const std::string path = (std::filesystem::temp_directory_path() / "mxr_test_pose_camera.yml").string();
  auto error_for = [&](const std::string& text) {
    std::ofstream(path) << text;
    try {
      mxr::read_camera_file(path);
    } catch (const mxr::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(error_for("%YAML:1.0\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0. ]\n") ==
        "camera file '" + path + "': K holds 2 values for 3x3");
  CHECK(error_for("%YAML:1.0\nK: !!opencv-matrix\n   rows: 100000\n   cols: 3\n   dt: d\n   data: [ 1. ]\n") ==
        "camera file '" + path + "': K is 100000x3, more than 16 a side or empty");
  CHECK(error_for("%YAML:1.0\nK: [ 1, 2 ]\n") ==
        "camera file '" + path + "': K is not an opencv-matrix (rows, cols, dt, data)");
  CHECK(error_for("%YAML:1.0\n- 1\n- 2\n") ==
        "camera file '" + path + "' holds no map of keys (such as K1: !!opencv-matrix ...)");
  const std::string K = "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n";
  CHECK(error_for("%YAML:1.0\n" + K + "D: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 0., 0., 0., 0. ]\n") ==
        "camera file '" + path + "': D must be a row or column of 4, 5, 8, 12 or 14 coefficients (got 2x2)");
  CHECK(error_for("%YAML:1.0\n" + K).empty());
  std::filesystem::remove(path);
}
