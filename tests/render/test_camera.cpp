// Camera math: OpenCV intrinsics and poses to OpenGL clip space, off-axis stereo
// parallax (thesis 2.6.2), letterboxing. No GL context needed.
#include <doctest/doctest.h>

#include <opencv2/calib3d.hpp>

#include "render/camera.hpp"

using namespace mxr::render;

namespace {

// Window coordinates of a camera-frame point under `P`, minus OpenCV's half-pixel.
cv::Point2d project(const glm::dmat4& P, const Intrinsics& K, const glm::dvec3& x) {
  const glm::dvec4 c = P * glm::dvec4(x, 1.0);
  return {(c.x / c.w + 1) * K.width / 2 - 0.5, (c.y / c.w + 1) * K.height / 2 - 0.5};
}

}  // namespace

TEST_CASE("projection_from_K puts points where cv::projectPoints does") {
  const Intrinsics K{612.5, 598.0, 301.2, 255.7, 640, 480};
  const glm::dmat4 P = projection_from_K(K, 0.05, 20);
  const cv::Matx33d Kcv(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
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
  const Intrinsics K{500, 500, 319.5, 239.5, 640, 480};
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
  const Intrinsics K{500, 500, 319.5, 239.5, 640, 480};
  const double B = 0.08, S = 1.5;
  const auto eyes = off_axis_eyes(K, B, S);
  for (double W : {0.5, 1.0, 1.5, 3.0, 15.0}) {
    CAPTURE(W);
    for (double x : {-0.2, 0.0, 0.3}) {
      const glm::dvec4 X(x, 0.1, W, 1);
      const cv::Point2d l = project(projection_from_K(eyes[0].K, 0.01, 100), eyes[0].K,
                                    glm::dvec3(eyes[0].from_reference * X));
      const cv::Point2d r = project(projection_from_K(eyes[1].K, 0.01, 100), eyes[1].K,
                                    glm::dvec3(eyes[1].from_reference * X));
      CHECK(r.x - l.x == doctest::Approx(parallax_px(K, B, S, W)).epsilon(1e-9));
      CHECK(r.y == doctest::Approx(l.y));  // eyes on one horizontal line: no vertical parallax
    }
  }
  // At screen depth both eyes see the reference camera's pixel.
  const cv::Point2d l = project(projection_from_K(eyes[0].K, 0.01, 100), eyes[0].K,
                                glm::dvec3(eyes[0].from_reference * glm::dvec4(0, 0, S, 1)));
  CHECK(l.x == doctest::Approx(K.cx));
}

TEST_CASE("rig_eyes: the right eye sees X2 = R X1 + T through K2") {
  const cv::Mat K1 = (cv::Mat_<double>(3, 3) << 500, 0, 320, 0, 505, 240, 0, 0, 1);
  const cv::Mat K2 = (cv::Mat_<double>(3, 3) << 510, 0, 310, 0, 512, 245, 0, 0, 1);
  cv::Mat R;
  cv::Rodrigues(cv::Vec3d(0.01, -0.03, 0.02), R);
  const cv::Mat T = (cv::Mat_<double>(3, 1) << -0.06, 0.001, 0.002);
  const auto eyes = rig_eyes(K1, K2, R, T, {640, 480});
  CHECK(eyes[0].K.fx == 500);
  CHECK(eyes[1].K.cy == 245);
  const cv::Vec3d X(0.1, -0.05, 0.9);
  const cv::Mat X2 = R * cv::Mat(X) + T;
  const glm::dvec4 got = eyes[1].from_reference * glm::dvec4(X[0], X[1], X[2], 1);
  for (int i = 0; i < 3; ++i) CHECK(got[i] == doctest::Approx(X2.at<double>(i)));
}

TEST_CASE("letterbox keeps the aspect ratio when a window is resized") {
  CHECK(letterbox({640, 480}, {640, 480}) == cv::Rect(0, 0, 640, 480));
  CHECK(letterbox({640, 480}, {1000, 500}) == cv::Rect(166, 0, 667, 500));  // pillarbox
  CHECK(letterbox({1280, 480}, {800, 800}) == cv::Rect(0, 250, 800, 300));  // letterbox
  const cv::Rect r = letterbox({640, 480}, {1917, 1033});
  CHECK(static_cast<double>(r.width) / r.height == doctest::Approx(640.0 / 480).epsilon(0.002));
}
