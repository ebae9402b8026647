#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "nodes/extract/shadow.hpp"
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

// A greenish background; an object (red, also darker than the background, so only its
// hue gives it away) and the object's shadow: the background with V scaled by 0.6.
struct Scene {
  cv::Mat background{40, 60, CV_8UC3, cv::Scalar(90, 140, 120)};
  cv::Mat image, foreground, object_mask, shadow_mask;
  cv::Rect object{5, 5, 12, 10}, shadow{20, 8, 25, 20}, dark_object{48, 30, 8, 6};
  Scene() {
    image = background.clone();
    image(object).setTo(cv::Scalar(0, 0, 200));
    image(dark_object).setTo(cv::Scalar(0, 0, 100));  // V ratio 0.71, hue 0 vs 42
    // Scaling B, G and R by 0.6 scales V by 0.6 and keeps H and S (up to rounding).
    cv::Mat region = image(shadow);
    region.convertTo(region, -1, 0.6);
    foreground = cv::Mat::zeros(background.size(), CV_8UC1);
    object_mask = foreground.clone();
    shadow_mask = foreground.clone();
    for (const cv::Rect& r : {object, shadow, dark_object}) foreground(r).setTo(255);
    object_mask(object).setTo(255);
    object_mask(dark_object).setTo(255);
    shadow_mask(shadow).setTo(255);
  }
};

}  // namespace

TEST_CASE("shadow_suppress: the shadow is removed, the objects are kept") {
  Scene s;
  cv::Mat object, shadow;
  mxr::shadow_suppress(s.image, s.background, s.foreground, {}, object, shadow);
  CHECK(same(object, s.object_mask));
  CHECK(same(shadow, s.shadow_mask));
}

TEST_CASE("shadow_suppress: each condition of eq. 4.2.4 can reject a shadow") {
  Scene s;
  cv::Mat object, shadow;
  mxr::ShadowParams p;
  p.alpha = 0.65;  // the shadow's V ratio (0.6) is now too dark
  mxr::shadow_suppress(s.image, s.background, s.foreground, p, object, shadow);
  CHECK(cv::countNonZero(shadow) == 0);
  CHECK(same(object, s.foreground));
  p = {};
  p.beta = 0.55;
  mxr::shadow_suppress(s.image, s.background, s.foreground, p, object, shadow);
  CHECK(cv::countNonZero(shadow) == 0);
  p = {};
  p.tau_h = 50;  // with saturation free too, the dark red object (hue 42 away) is shadow
  p.tau_s = 200;
  mxr::shadow_suppress(s.image, s.background, s.foreground, p, object, shadow);
  cv::Mat both = s.shadow_mask.clone();
  both(s.dark_object).setTo(255);
  CHECK(same(shadow, both));
  p = {};
  p.tau_s = -10;  // a shadow must now lower saturation by 10; this one keeps it
  mxr::shadow_suppress(s.image, s.background, s.foreground, p, object, shadow);
  CHECK(cv::countNonZero(shadow) == 0);
}

TEST_CASE("shadow_suppress: only foreground pixels can be shadow") {
  Scene s;
  cv::Mat object, shadow;
  const cv::Mat empty = cv::Mat::zeros(s.background.size(), CV_8UC1);
  mxr::shadow_suppress(s.image, s.background, empty, {}, object, shadow);
  CHECK(cv::countNonZero(object) == 0);
  CHECK(cv::countNonZero(shadow) == 0);
}

TEST_CASE("shadow_suppress: hue difference is circular") {
  // Background hue 178, image hue 2 (a darker red): 4 apart, not 176.
  cv::Mat bg(2, 2, CV_8UC3, cv::Scalar(20, 0, 200));
  cv::Mat img(2, 2, CV_8UC3, cv::Scalar(0, 5, 140));
  cv::Mat hsv_bg, hsv_img;
  cv::cvtColor(bg, hsv_bg, cv::COLOR_BGR2HSV);
  cv::cvtColor(img, hsv_img, cv::COLOR_BGR2HSV);
  REQUIRE(hsv_bg.at<cv::Vec3b>(0, 0)[0] > 170);
  REQUIRE(hsv_img.at<cv::Vec3b>(0, 0)[0] < 5);
  cv::Mat fg(2, 2, CV_8UC1, cv::Scalar(255)), object, shadow;
  mxr::ShadowParams p;
  p.tau_h = 10;
  mxr::shadow_suppress(img, bg, fg, p, object, shadow);
  CHECK(cv::countNonZero(shadow) == 4);
}

TEST_CASE("shadow_suppress rejects mismatched inputs") {
  Scene s;
  cv::Mat object, shadow;
  CHECK_THROWS_AS(mxr::shadow_suppress(s.image, s.background(cv::Rect(0, 0, 10, 10)),
                                       s.foreground, {}, object, shadow),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::shadow_suppress(s.image, s.background, cv::Mat(3, 3, CV_8UC1), {}, object,
                                       shadow),
                  mxr::Error);
}

TEST_CASE("extract.shadow node") {
  const mxr::Registry reg = extract_registry();
  Scene s;
  mxr::NodeRunner r(reg, "extract.shadow");
  r.push("image", s.image, 1);
  r.push("mask", s.foreground, 1);
  r.run();
  // No background yet: the mask passes through.
  CHECK(same(r.output<cv::Mat>("mask", 0), s.foreground));
  CHECK(cv::countNonZero(r.output<cv::Mat>("shadow", 0)) == 0);
  r.push("background", s.background, 2);
  r.push("image", s.image, 2);
  r.push("mask", s.foreground, 2);
  r.push("image", s.image, 3);
  r.push("mask", s.foreground, 3);
  r.run();
  CHECK(same(r.output<cv::Mat>("mask", 1), s.object_mask));
  CHECK(same(r.output<cv::Mat>("shadow", 1), s.shadow_mask));
  CHECK(same(r.output<cv::Mat>("mask", 2), s.object_mask));

  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.shadow", {{"alpha", 0.9}, {"beta", 0.5}}),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.shadow", {{"tau_h", 120}}), mxr::Error);
}
