#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "nodes/extract/colour.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"

namespace {

mxr::Registry extract_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_extract_nodes(r);
  return r;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// OpenCV's own chain: cvtColor + inRange (two ranges OR'ed when the hue wraps).
cv::Mat reference(const cv::Mat& bgr, const mxr::HsvRange& r) {
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  if (r.h_min <= r.h_max) {
    cv::inRange(hsv, cv::Scalar(r.h_min, r.s_min, r.v_min), cv::Scalar(r.h_max, r.s_max, r.v_max),
                mask);
  } else {
    cv::Mat high;
    cv::inRange(hsv, cv::Scalar(r.h_min, r.s_min, r.v_min), cv::Scalar(179, r.s_max, r.v_max), mask);
    cv::inRange(hsv, cv::Scalar(0, r.s_min, r.v_min), cv::Scalar(r.h_max, r.s_max, r.v_max), high);
    mask |= high;
  }
  return mask;
}

// A grey background with three pure-colour patches: green (H 60), red (H 0) and a red
// leaning to magenta (H 175).
struct Patches {
  cv::Mat image;
  cv::Rect green{10, 10, 20, 10}, red{40, 10, 20, 10}, magenta_red{10, 30, 20, 10};
  Patches() : image(60, 80, CV_8UC3, cv::Scalar(128, 128, 128)) {
    image(green).setTo(cv::Scalar(0, 255, 0));
    image(red).setTo(cv::Scalar(0, 0, 255));
    image(magenta_red).setTo(cv::Scalar(40, 0, 255));
  }
  cv::Mat mask_of(std::initializer_list<cv::Rect> rects) const {
    cv::Mat m = cv::Mat::zeros(image.size(), CV_8UC1);
    for (const cv::Rect& r : rects) m(r).setTo(255);
    return m;
  }
};

}  // namespace

TEST_CASE("colour_extract is bit-exact with cvtColor + inRange on random pixels") {
  cv::Mat image(97, 131, CV_8UC3);  // odd sizes: tails of the vector loop
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  const mxr::HsvRange ranges[] = {{0, 179, 0, 255, 0, 255},   {20, 50, 10, 255, 5, 250},
                                  {170, 10, 30, 200, 40, 255}, {0, 0, 0, 255, 0, 255},
                                  {179, 179, 1, 255, 1, 255},  {90, 89, 0, 255, 0, 255}};
  for (const auto& r : ranges) {
    CAPTURE(r.h_min);
    CAPTURE(r.h_max);
    cv::Mat mask;
    mxr::colour_extract(image, r, mask);
    CHECK(same(mask, reference(image, r)));
  }
  // A non-continuous view (ROI) goes row by row.
  cv::Mat mask;
  const cv::Mat view = image(cv::Rect(3, 5, 60, 40));
  mxr::colour_extract(view, ranges[1], mask);
  CHECK(same(mask, reference(view, ranges[1])));
}

TEST_CASE("colour_extract: a patch of known hue, inclusive bounds") {
  Patches p;
  cv::Mat mask;
  mxr::colour_extract(p.image, {60, 60, 50, 255, 0, 255}, mask);
  CHECK(same(mask, p.mask_of({p.green})));
  mxr::colour_extract(p.image, {61, 100, 50, 255, 0, 255}, mask);
  CHECK(same(mask, p.mask_of({})));
  mxr::colour_extract(p.image, {30, 59, 50, 255, 0, 255}, mask);
  CHECK(same(mask, p.mask_of({})));
  // Grey has hue 0 but saturation 0: s_min keeps it out; s_min 0 lets it in.
  mxr::colour_extract(p.image, {0, 0, 0, 255, 0, 255}, mask);
  CHECK(cv::countNonZero(mask) == static_cast<int>(p.image.total()) - p.green.area() - p.magenta_red.area());
  // The value bounds are inclusive too: the patches all have V = 255.
  mxr::colour_extract(p.image, {0, 179, 50, 255, 255, 255}, mask);
  CHECK(same(mask, p.mask_of({p.green, p.red, p.magenta_red})));
  mxr::colour_extract(p.image, {0, 179, 50, 255, 0, 254}, mask);
  CHECK(same(mask, p.mask_of({})));
}

TEST_CASE("colour_extract: hue range wrapping around red") {
  Patches p;
  cv::Mat mask;
  mxr::colour_extract(p.image, {170, 10, 50, 255, 0, 255}, mask);
  CHECK(same(mask, p.mask_of({p.red, p.magenta_red})));
  mxr::colour_extract(p.image, {175, 0, 50, 255, 0, 255}, mask);  // both ends inclusive
  CHECK(same(mask, p.mask_of({p.red, p.magenta_red})));
  mxr::colour_extract(p.image, {176, 0, 50, 255, 0, 255}, mask);
  CHECK(same(mask, p.mask_of({p.red})));
  mxr::colour_extract(p.image, {10, 170, 50, 255, 0, 255}, mask);  // not wrapping
  CHECK(same(mask, p.mask_of({p.green})));
}

TEST_CASE("colour_extract rejects images that are not 8-bit BGR") {
  cv::Mat mask;
  CHECK_THROWS_AS(mxr::colour_extract(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), {}, mask),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::colour_extract(cv::Mat(4, 4, CV_32FC3, cv::Scalar(0)), {}, mask),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::colour_extract(cv::Mat(), {}, mask), mxr::Error);
}

TEST_CASE("extract.colour node: params, output, errors") {
  const mxr::Registry reg = extract_registry();
  Patches p;
  mxr::NodeRunner r(reg, "extract.colour", {{"h_min", 170}, {"h_max", 10}, {"s_min", 50}});
  r.push("image", p.image, 1);
  r.push("image", p.image, 2);
  r.run();
  REQUIRE(r.outputs("mask").size() == 2);
  CHECK(same(r.output<cv::Mat>("mask", 0), p.mask_of({p.red, p.magenta_red})));
  CHECK(same(r.output<cv::Mat>("mask", 1), p.mask_of({p.red, p.magenta_red})));
  // Emitted masks are distinct buffers while both are held downstream.
  CHECK(r.output<cv::Mat>("mask", 0).data != r.output<cv::Mat>("mask", 1).data);

  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.colour", {{"h_min", 180}}), mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.colour", {{"s_min", 200}, {"s_max", 100}}),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.colour", {{"hue", 3}}), mxr::Error);
  mxr::NodeRunner gray(reg, "extract.colour");
  gray.push("image", cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), 1);
  CHECK_THROWS_AS(gray.run(), mxr::Error);
}
