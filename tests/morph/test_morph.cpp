#include <doctest/doctest.h>

#include "nodes/morph/morph.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"

namespace {

mxr::Registry morph_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_morph_nodes(r);
  return r;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

cv::Mat square_with_noise(cv::Mat* square_only) {
  cv::Mat m = cv::Mat::zeros(40, 50, CV_8UC1);
  m(cv::Rect(10, 12, 9, 9)).setTo(255);
  if (square_only) *square_only = m.clone();
  for (cv::Point p : {cv::Point(2, 2), cv::Point(30, 5), cv::Point(45, 35), cv::Point(0, 39)})
    m.at<std::uint8_t>(p) = 255;
  m(cv::Rect(35, 20, 2, 2)).setTo(255);  // a 2x2 speck is smaller than the kernel too
  return m;
}

}  // namespace

TEST_CASE("opening removes isolated pixels and keeps a 9x9 square") {
  cv::Mat square;
  const cv::Mat noisy = square_with_noise(&square);
  cv::Mat out;
  mxr::morph(noisy, mxr::MorphOp::Open, mxr::structuring_element(mxr::ElementShape::Rect, 3), 1, out);
  CHECK(same(out, square));
}

TEST_CASE("erosion, dilation and closing of a square by a 3x3 box") {
  cv::Mat square;
  square_with_noise(&square);
  const cv::Mat k = mxr::structuring_element(mxr::ElementShape::Rect, 3);
  cv::Mat out, expected = cv::Mat::zeros(square.size(), CV_8UC1);
  mxr::morph(square, mxr::MorphOp::Erode, k, 1, out);
  expected(cv::Rect(11, 13, 7, 7)).setTo(255);
  CHECK(same(out, expected));
  mxr::morph(square, mxr::MorphOp::Dilate, k, 2, out);
  expected.setTo(0);
  expected(cv::Rect(8, 10, 13, 13)).setTo(255);
  CHECK(same(out, expected));
  cv::Mat holed = square.clone();
  holed.at<std::uint8_t>(16, 14) = 0;
  mxr::morph(holed, mxr::MorphOp::Close, k, 1, out);
  CHECK(same(out, square));
  // The image border neither erodes nor dilates: a full mask stays full.
  const cv::Mat full(10, 10, CV_8UC1, cv::Scalar(255));
  mxr::morph(full, mxr::MorphOp::Erode, k, 3, out);
  CHECK(cv::countNonZero(out) == 100);
}

TEST_CASE("structuring elements") {
  const cv::Mat cross = mxr::structuring_element(mxr::ElementShape::Cross, 3);
  const cv::Mat expected = (cv::Mat_<std::uint8_t>(3, 3) << 0, 1, 0, 1, 1, 1, 0, 1, 0);
  CHECK(same(cross, expected));
  CHECK(cv::countNonZero(mxr::structuring_element(mxr::ElementShape::Rect, 5)) == 25);
  const cv::Mat ellipse = mxr::structuring_element(mxr::ElementShape::Ellipse, 5);
  CHECK(ellipse.at<std::uint8_t>(0, 0) == 0);
  CHECK(ellipse.at<std::uint8_t>(2, 2) == 1);
}

TEST_CASE("morph.* nodes") {
  const mxr::Registry reg = morph_registry();
  cv::Mat square;
  const cv::Mat noisy = square_with_noise(&square);
  mxr::NodeRunner open(reg, "morph.open", {{"shape", "rect"}, {"size", 3}});
  open.push("mask", noisy, 1);
  open.run();
  CHECK(same(open.output<cv::Mat>("mask", 0), square));

  mxr::NodeRunner erode(reg, "morph.erode", {{"size", 9}});
  erode.push("mask", square, 1);
  erode.run();
  CHECK(cv::countNonZero(erode.output<cv::Mat>("mask", 0)) == 1);  // only the centre survives

  mxr::NodeRunner dilate(reg, "morph.dilate", {{"shape", "cross"}, {"size", 3}});
  cv::Mat dot = cv::Mat::zeros(5, 5, CV_8UC1);
  dot.at<std::uint8_t>(2, 2) = 255;
  dilate.push("mask", dot, 1);
  dilate.run();
  CHECK(cv::countNonZero(dilate.output<cv::Mat>("mask", 0)) == 5);

  CHECK_THROWS_AS(mxr::NodeRunner(reg, "morph.close", {{"size", 4}}), mxr::Error);  // even
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "morph.close", {{"iterations", 0}}), mxr::Error);
  mxr::NodeRunner bad(reg, "morph.open");
  bad.push("mask", cv::Mat(5, 5, CV_8UC3, cv::Scalar(0)), 1);
  CHECK_THROWS_AS(bad.run(), mxr::Error);
}
