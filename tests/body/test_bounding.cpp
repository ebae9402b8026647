#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "nodes/body/bounding.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"

namespace {

mxr::Registry body_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_body_nodes(r);
  return r;
}

// Three squares of different sizes; the middle one is the largest.
cv::Mat three_blobs() {
  cv::Mat m = cv::Mat::zeros(120, 160, CV_8UC1);
  m(cv::Rect(5, 5, 10, 10)).setTo(255);     // contour area 9 x 9 = 81
  m(cv::Rect(40, 30, 31, 21)).setTo(255);   // 30 x 20 = 600
  m(cv::Rect(100, 80, 16, 16)).setTo(255);  // 15 x 15 = 225
  return m;
}

}  // namespace

TEST_CASE("find_blobs: the largest blob, its bbox, centre and area") {
  const mxr::Blobs2d blobs = mxr::find_blobs(three_blobs(), {});
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].bbox == cv::Rect(40, 30, 31, 21));
  CHECK(blobs[0].centre.x == doctest::Approx(55));  // pixel centres 40..70
  CHECK(blobs[0].centre.y == doctest::Approx(40));
  CHECK(blobs[0].area == doctest::Approx(600));
  CHECK(blobs[0].ellipse.center.x == doctest::Approx(55));
  CHECK(blobs[0].ellipse.size.width == doctest::Approx(31));
  CHECK(blobs[0].ellipse.size.height == doctest::Approx(21));
}

TEST_CASE("find_blobs: several blobs largest first, min_area") {
  mxr::BlobOptions o;
  o.max_count = 5;
  mxr::Blobs2d blobs = mxr::find_blobs(three_blobs(), o);
  REQUIRE(blobs.size() == 3);
  CHECK(blobs[0].area == doctest::Approx(600));
  CHECK(blobs[1].bbox == cv::Rect(100, 80, 16, 16));
  CHECK(blobs[2].bbox == cv::Rect(5, 5, 10, 10));
  o.min_area = 100;
  blobs = mxr::find_blobs(three_blobs(), o);
  CHECK(blobs.size() == 2);
  o.max_count = 2;
  o.min_area = 0;
  CHECK(mxr::find_blobs(three_blobs(), o).size() == 2);
}

TEST_CASE("find_blobs: canny edges give the same boxes within a pixel") {
  mxr::BlobOptions o;
  o.method = mxr::BlobMethod::Canny;
  o.max_count = 3;
  mxr::BlobOptions plain;
  plain.max_count = 3;
  const mxr::Blobs2d direct = mxr::find_blobs(three_blobs(), plain);
  const mxr::Blobs2d edges = mxr::find_blobs(three_blobs(), o);
  REQUIRE(edges.size() == 3);
  for (int i = 0; i < 3; ++i) {
    CAPTURE(i);
    CHECK(std::abs(edges[i].bbox.x - direct[i].bbox.x) <= 1);
    CHECK(std::abs(edges[i].bbox.y - direct[i].bbox.y) <= 1);
    CHECK(std::abs(edges[i].bbox.br().x - direct[i].bbox.br().x) <= 1);
    CHECK(std::abs(edges[i].bbox.br().y - direct[i].bbox.br().y) <= 1);
  }
}

TEST_CASE("find_blobs: a fitted ellipse") {
  cv::Mat m = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::ellipse(m, cv::Point(100, 90), cv::Size(60, 30), 30, 0, 360, cv::Scalar(255), cv::FILLED);
  mxr::BlobOptions o;
  o.shape = mxr::BlobShape::Ellipse;
  const mxr::Blobs2d blobs = mxr::find_blobs(m, o);
  REQUIRE(blobs.size() == 1);
  const cv::RotatedRect& e = blobs[0].ellipse;
  CHECK(e.center.x == doctest::Approx(100).epsilon(0.01));
  CHECK(e.center.y == doctest::Approx(90).epsilon(0.01));
  CHECK(std::max(e.size.width, e.size.height) == doctest::Approx(120).epsilon(0.03));
  CHECK(std::min(e.size.width, e.size.height) == doctest::Approx(60).epsilon(0.03));
  CHECK(blobs[0].centre.x == doctest::Approx(e.center.x));
}

TEST_CASE("find_blobs: empty mask, tiny contours and bad input") {
  CHECK(mxr::find_blobs(cv::Mat::zeros(10, 10, CV_8UC1), {}).empty());
  CHECK(mxr::find_blobs(cv::Mat(), {}).empty());
  cv::Mat dot = cv::Mat::zeros(10, 10, CV_8UC1);
  dot.at<std::uint8_t>(4, 4) = 255;
  mxr::BlobOptions o;
  o.shape = mxr::BlobShape::Ellipse;  // one contour point: no fitEllipse, no crash
  const mxr::Blobs2d one = mxr::find_blobs(dot, o);
  REQUIRE(one.size() == 1);
  CHECK(one[0].bbox == cv::Rect(4, 4, 1, 1));
  CHECK_THROWS_AS(mxr::find_blobs(cv::Mat(10, 10, CV_8UC3, cv::Scalar(0)), {}), mxr::Error);
}

TEST_CASE("body.bounding_box and body.bounding_ellipse nodes") {
  const mxr::Registry reg = body_registry();
  mxr::NodeRunner box(reg, "body.bounding_box", {{"max_count", 2}});
  box.push("mask", three_blobs(), 1);
  box.push("mask", cv::Mat(cv::Mat::zeros(120, 160, CV_8UC1)), 2);
  box.run();
  const auto& blobs = box.output<mxr::Blobs2d>("blobs", 0);
  REQUIRE(blobs.size() == 2);
  CHECK(blobs[0].bbox == cv::Rect(40, 30, 31, 21));
  CHECK(box.output<mxr::Blobs2d>("blobs", 1).empty());  // no blob: an empty list

  mxr::NodeRunner ellipse(reg, "body.bounding_ellipse", {{"method", "canny"}, {"canny_ratio", 2.5}});
  ellipse.push("mask", three_blobs(), 1);
  ellipse.run();
  REQUIRE(ellipse.output<mxr::Blobs2d>("blobs", 0).size() == 1);
  CHECK(ellipse.output<mxr::Blobs2d>("blobs", 0)[0].centre.x == doctest::Approx(55).epsilon(0.02));

  CHECK_THROWS_AS(mxr::NodeRunner(reg, "body.bounding_box", {{"canny_ratio", 4}}), mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "body.bounding_box", {{"max_count", 0}}), mxr::Error);
}
