// Camera math: OpenCV intrinsics and poses to OpenGL clip space, off-axis stereo
// parallax (thesis 2.6.2), letterboxing. No GL context needed.
#include <doctest/doctest.h>

#include <opencv2/calib3d.hpp>

#include "render/camera.hpp"

using namespace mxr::render;

namespace {

// Window coordinates of a camera-frame point under `P`, minus OpenCV's half-pixel.
cv::Point2d project(const glm::dmat4& P, const mxr::CameraModel& K, const glm::dvec3& x) {
  const glm::dvec4 c = P * glm::dvec4(x, 1.0);
  return {(c.x / c.w + 1) * K.size.width / 2 - 0.5, (c.y / c.w + 1) * K.size.height / 2 - 0.5};
}

}  // namespace

TEST_CASE("projection_from_K puts points where cv::projectPoints does") {
  const mxr::CameraModel K = mxr::pinhole_camera(612.5, 598.0, 301.2, 255.7, {640, 480});
  const glm::dmat4 P = projection_from_K(K, 0.05, 20);
  const cv::Matx33d Kcv = K.K;
  std::vector<cv::Point3d> points = {{0, 0, 1}, {0.3, -0.2, 0.8}, {-0.5, 0.4, 2.5}, {0.01, 0.02, 0.06}};
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), Kcv, cv::noArray(), expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Point2d got = project(P, K, {points[i].x, points[i].y, points[i].z});
    CHECK(got.x == doctest::Approx(expected[i].x).epsilon(1e-12));
    CHECK(got.y == doctest::Approx(expected[i].y).epsilon(1e-12));
  }
}

TEST_CASE("projection_from_K maps near to depth -1 and far to +1") {
  const mxr::CameraModel K = mxr::pinhole_camera(500, 500, 319.5, 239.5, {640, 480});
  const glm::dmat4 P = projection_from_K(K, 0.1, 10);
  const auto ndc_z = [&](double z) {
    const glm::dvec4 c = P * glm::dvec4(0, 0, z, 1);
    return c.z / c.w;
  };
  CHECK(ndc_z(0.1) == doctest::Approx(-1));
  CHECK(ndc_z(10) == doctest::Approx(1));
  CHECK(ndc_z(1) < ndc_z(2));  // nearer is smaller: GL_LESS keeps the nearest surface
}

TEST_CASE("projection_from_pixels maps pixel centres to their window centres") {
  const glm::dmat4 P = projection_from_pixels(640, 480);
  const glm::dvec4 a = P * glm::dvec4(0, 0, 0, 1), b = P * glm::dvec4(639, 479, 0, 1);
  CHECK((a.x + 1) * 320 == doctest::Approx(0.5));
  CHECK((a.y + 1) * 240 == doctest::Approx(0.5));
  CHECK((b.x + 1) * 320 == doctest::Approx(639.5));
  CHECK((b.y + 1) * 240 == doctest::Approx(479.5));
}

TEST_CASE("parallax follows the thesis: 0 at S, -2B at S/3, 0.9B at 10S, 0.99B at 100S") {
  const double B = 0.065, S = 2.0;
  CHECK(parallax(B, S, S) == doctest::Approx(0));
  CHECK(parallax(B, S, S / 3) == doctest::Approx(-2 * B));
  CHECK(parallax(B, S, 10 * S) == doctest::Approx(0.9 * B));
  CHECK(parallax(B, S, 100 * S) == doctest::Approx(0.99 * B));
}

TEST_CASE("off-axis eyes give a point at depth W the parallax B (1 - S / W)") {
  const mxr::CameraModel K = mxr::pinhole_camera(500, 500, 319.5, 239.5, {640, 480});
  const double B = 0.08, S = 1.5;
  const auto eyes = off_axis_eyes(K, B, S);
  for (double W : {0.5, 1.0, 1.5, 3.0, 15.0}) {
    CAPTURE(W);
    for (double x : {-0.2, 0.0, 0.3}) {
      const glm::dvec4 X(x, 0.1, W, 1);
      const cv::Point2d l = project(projection_from_K(eyes[0].camera, 0.01, 100), eyes[0].camera,
                                    glm::dvec3(eyes[0].from_reference * X));
      const cv::Point2d r = project(projection_from_K(eyes[1].camera, 0.01, 100), eyes[1].camera,
                                    glm::dvec3(eyes[1].from_reference * X));
      CHECK(r.x - l.x == doctest::Approx(parallax_px(K, B, S, W)).epsilon(1e-9));
      CHECK(r.y == doctest::Approx(l.y));  // eyes on one horizontal line: no vertical parallax
    }
  }
  // At screen depth both eyes see the reference camera's pixel.
  const cv::Point2d l = project(projection_from_K(eyes[0].camera, 0.01, 100), eyes[0].camera,
                                glm::dvec3(eyes[0].from_reference * glm::dvec4(0, 0, S, 1)));
  CHECK(l.x == doctest::Approx(K.cx()));
}

TEST_CASE("rig_eyes: the rectified pair, the right eye at X2 = X1 + t through P2 = K2 [I | t]") {
  mxr::Rig rig;
  rig.image_size = {640, 480};
  rig.P1 = (cv::Mat_<double>(3, 4) << 500, 0, 320, 0, 0, 500, 240, 0, 0, 0, 1, 0);
  // A horizontal rig 6 cm wide whose right principal point is 10 px off the left one.
  rig.P2 = (cv::Mat_<double>(3, 4) << 500, 0, 330, -500 * 0.06, 0, 500, 240, 0, 0, 0, 1, 0);
  const auto eyes = rig_eyes(rig);
  CHECK(eyes[0].camera.fx() == 500);
  CHECK(eyes[1].camera.cx() == 330);
  CHECK(eyes[1].camera.size == cv::Size(640, 480));
  // The right eye's pixel of a point is P2's.
  const cv::Vec4d X(0.1, -0.05, 0.9, 1);
  const cv::Vec3d x2 = cv::Matx34d(rig.P2.ptr<double>()) * X;
  const glm::dvec4 in_right = eyes[1].from_reference * glm::dvec4(X[0], X[1], X[2], 1);
  const cv::Point2d got = project(projection_from_K(eyes[1].camera, 0.01, 100), eyes[1].camera,
                                  glm::dvec3(in_right));
  CHECK(got.x == doctest::Approx(x2[0] / x2[2]));
  CHECK(got.y == doctest::Approx(x2[1] / x2[2]));
  rig.P2 = cv::Mat();
  CHECK_THROWS_AS(rig_eyes(rig), mxr::Error);
}
