#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/extract/foreground.hpp"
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

cv::Mat mask_at(cv::Size size, std::initializer_list<cv::Point> points) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  for (cv::Point p : points) m.at<std::uint8_t>(p) = 255;
  return m;
}

const cv::Scalar kBackground(100, 120, 140);

}  // namespace

TEST_CASE("foreground_gray: strictly above the threshold, both signs") {
  cv::Mat bg(8, 37, CV_8UC1, cv::Scalar(100));
  cv::Mat img = bg.clone();
  img.at<std::uint8_t>(1, 1) = 131;  // +31
  img.at<std::uint8_t>(2, 2) = 130;  // +30: not above
  img.at<std::uint8_t>(3, 36) = 69;  // -31
  img.at<std::uint8_t>(4, 4) = 70;   // -30
  img.at<std::uint8_t>(5, 5) = 255;
  cv::Mat mask;
  mxr::foreground_gray(img, bg, 30, mask);
  CHECK(same(mask, mask_at(bg.size(), {{1, 1}, {36, 3}, {5, 5}})));
  mxr::foreground_gray(img, bg, 255, mask);
  CHECK(cv::countNonZero(mask) == 0);
}

TEST_CASE("foreground_bgr: any channel vs all channels (ForegroundExtractor1)") {
  cv::Mat bg(6, 33, CV_8UC3, kBackground);
  cv::Mat img = bg.clone();
  img.at<cv::Vec3b>(1, 1) = {140, 120, 140};  // one channel +40
  img.at<cv::Vec3b>(2, 2) = {60, 160, 180};   // all channels 40 off
  img.at<cv::Vec3b>(3, 32) = {131, 151, 171}; // all +31
  img.at<cv::Vec3b>(4, 4) = {130, 151, 171};  // one channel only +30
  cv::Mat mask;
  mxr::foreground_bgr(img, bg, 30, mxr::ChannelCombine::Any, mask);
  CHECK(same(mask, mask_at(bg.size(), {{1, 1}, {2, 2}, {32, 3}, {4, 4}})));
  mxr::foreground_bgr(img, bg, 30, mxr::ChannelCombine::All, mask);
  CHECK(same(mask, mask_at(bg.size(), {{2, 2}, {32, 3}})));
}

TEST_CASE("foreground_euclidean: sqrt(dB^2 + dG^2 + dR^2) > threshold (ForegroundExtractor2)") {
  cv::Mat bg(5, 20, CV_8UC3, kBackground);
  cv::Mat img = bg.clone();
  img.at<cv::Vec3b>(1, 1) = {103, 124, 140};  // distance exactly 5
  img.at<cv::Vec3b>(2, 2) = {120, 140, 160};  // 34.6
  img.at<cv::Vec3b>(3, 3) = {83, 103, 123};   // 29.4
  cv::Mat mask;
  mxr::foreground_euclidean(img, bg, 5.0, mask);
  CHECK(same(mask, mask_at(bg.size(), {{2, 2}, {3, 3}})));
  mxr::foreground_euclidean(img, bg, 4.99, mask);
  CHECK(same(mask, mask_at(bg.size(), {{1, 1}, {2, 2}, {3, 3}})));
  mxr::foreground_euclidean(img, bg, 30.0, mask);
  CHECK(same(mask, mask_at(bg.size(), {{2, 2}})));
}

TEST_CASE("foreground functions reject mismatched or wrong-typed inputs") {
  cv::Mat mask;
  cv::Mat bgr(4, 4, CV_8UC3, kBackground);
  CHECK_THROWS_AS(mxr::foreground_bgr(bgr, cv::Mat(5, 4, CV_8UC3, kBackground), 30,
                                      mxr::ChannelCombine::All, mask),
                  mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::foreground_euclidean(bgr, cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), 30, mask),
                       doctest::Contains("background is 4x4 CV_8UC1, image is 4x4 CV_8UC3"), mxr::Error);
  CHECK_THROWS_AS(mxr::foreground_gray(bgr, bgr, 30, mask), mxr::Error);
}

TEST_CASE("extract.foreground node: background from the port, per method") {
  const mxr::Registry reg = extract_registry();
  cv::Mat bg(30, 40, CV_8UC3, kBackground);
  cv::Mat img = bg.clone();
  const cv::Rect object(5, 5, 9, 9);
  img(object).setTo(cv::Scalar(10, 20, 250));
  cv::Mat expected = cv::Mat::zeros(bg.size(), CV_8UC1);
  expected(object).setTo(255);

  for (const char* method : {"per_channel", "euclidean"}) {
    for (const char* space : {"gray", "bgr"}) {
      CAPTURE(method);
      CAPTURE(space);
      mxr::NodeRunner r(reg, "extract.foreground", {{"method", method}, {"space", space}});
      r.push("background", bg, 0);
      r.push("image", img, 1);
      r.run();
      CHECK(same(r.output<cv::Mat>("mask", 0), expected));
      CHECK(same(r.output<cv::Mat>("background", 0), bg));
    }
  }
}

TEST_CASE("extract.foreground node: background from a file") {
  const mxr::Registry reg = extract_registry();
  cv::Mat bg(12, 16, CV_8UC3, kBackground);
  const auto file = std::filesystem::temp_directory_path() / "mxr_test_foreground_bg.png";
  REQUIRE(cv::imwrite(file.string(), bg));
  mxr::NodeRunner r(reg, "extract.foreground", {{"background", file.string()}, {"method", "euclidean"}});
  cv::Mat img = bg.clone();
  img.at<cv::Vec3b>(3, 4) = {0, 0, 0};
  r.push("image", img, 1);
  r.run();
  CHECK(same(r.output<cv::Mat>("mask", 0), mask_at(bg.size(), {{4, 3}})));
}

TEST_CASE("extract.foreground node: a background file missing or not an image is an error naming it") {
  const mxr::Registry reg = extract_registry();
  const auto dir = std::filesystem::temp_directory_path();
  const std::string missing = (dir / "mxr_test_foreground_missing.png").string();
  std::filesystem::remove(missing);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(reg, "extract.foreground", {{"background", missing}}),
                       doctest::Contains(("'" + missing + "' does not exist").c_str()), mxr::Error);
  const std::string text = (dir / "mxr_test_foreground_text.png").string();
  std::ofstream(text) << "not a PNG";
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(reg, "extract.foreground", {{"background", text}}),
                       doctest::Contains(("'" + text + "' is not an image").c_str()), mxr::Error);
}

TEST_CASE("extract.foreground node: learned background, then a selective running average") {
  const mxr::Registry reg = extract_registry();
  cv::Mat a(20, 24, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat b(20, 24, CV_8UC3, cv::Scalar(112, 112, 112));
  cv::Mat img = a.clone();
  img(cv::Rect(2, 2, 5, 5)).setTo(cv::Scalar(200, 0, 0));
  img(cv::Rect(10, 10, 4, 4)).setTo(cv::Scalar(126, 126, 126));  // 20 from the mean: background

  mxr::NodeRunner r(reg, "extract.foreground",
                    {{"learn_frames", 2}, {"learn_rate", 0.5}, {"threshold", 30}, {"combine", "any"}});
  r.push("image", a, 1);
  r.push("image", b, 2);
  r.push("image", img, 3);
  r.run();
  REQUIRE(r.outputs("mask").size() == 3);
  CHECK(cv::countNonZero(r.output<cv::Mat>("mask", 0)) == 0);  // learning
  CHECK(cv::countNonZero(r.output<cv::Mat>("mask", 1)) == 0);
  cv::Mat expected = cv::Mat::zeros(a.size(), CV_8UC1);
  expected(cv::Rect(2, 2, 5, 5)).setTo(255);
  CHECK(same(r.output<cv::Mat>("mask", 2), expected));
  // The model is the mean of the learned frames...
  REQUIRE(r.outputs("background").size() == 1);
  CHECK(same(r.output<cv::Mat>("background", 0), cv::Mat(a.size(), CV_8UC3, cv::Scalar(106, 106, 106))));
  // ...and the next frame's model moved half way towards frame 3, only at background pixels.
  r.push("image", a, 4);
  r.run();
  const cv::Mat& model = r.output<cv::Mat>("background", 1);
  CHECK(model.at<cv::Vec3b>(3, 3) == cv::Vec3b(106, 106, 106));    // foreground: kept
  CHECK(model.at<cv::Vec3b>(11, 11) == cv::Vec3b(116, 116, 116));  // (106 + 126) / 2
  CHECK(model.at<cv::Vec3b>(0, 0) == cv::Vec3b(103, 103, 103));    // (106 + 100) / 2
  // The first model was not written over (packets are immutable).
  CHECK(same(r.output<cv::Mat>("background", 0), cv::Mat(a.size(), CV_8UC3, cv::Scalar(106, 106, 106))));
}

TEST_CASE("median_background: objects passing through do not stay in it") {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 5; ++i) {
    cv::Mat f(6, 8, CV_8UC3, kBackground);
    f(cv::Rect(i, 0, 2, 6)).setTo(cv::Scalar(0, 0, 255));  // a car moving right
    frames.push_back(f);
  }
  cv::Mat bg;
  mxr::median_background(frames, bg);
  CHECK(same(bg, cv::Mat(6, 8, CV_8UC3, kBackground)));
  const std::vector<cv::Mat> values = {cv::Mat(1, 1, CV_8UC1, cv::Scalar(9)), cv::Mat(1, 1, CV_8UC1, cv::Scalar(1)),
                                       cv::Mat(1, 1, CV_8UC1, cv::Scalar(4)), cv::Mat(1, 1, CV_8UC1, cv::Scalar(7))};
  mxr::median_background(values, bg);
  CHECK(bg.at<std::uint8_t>(0, 0) == 7);  // upper median of {1, 4, 7, 9}
  CHECK_THROWS_AS(mxr::median_background({}, bg), mxr::Error);
  CHECK_THROWS_AS(mxr::median_background({frames[0], values[0]}, bg), mxr::Error);
}

TEST_CASE("extract.foreground node: median-learned background") {
  const mxr::Registry reg = extract_registry();
  mxr::NodeRunner r(reg, "extract.foreground", {{"learn_frames", 3}, {"learn", "median"}});
  cv::Mat bg(10, 12, CV_8UC3, kBackground);
  for (int i = 0; i < 3; ++i) {
    cv::Mat f = bg.clone();
    f(cv::Rect(3 * i, 2, 3, 3)).setTo(cv::Scalar(255, 255, 255));
    r.push("image", f, i);
  }
  cv::Mat img = bg.clone();
  img(cv::Rect(8, 6, 2, 2)).setTo(cv::Scalar(0, 0, 0));
  r.push("image", img, 3);
  r.run();
  CHECK(same(r.output<cv::Mat>("background", 0), bg));
  cv::Mat expected = cv::Mat::zeros(bg.size(), CV_8UC1);
  expected(cv::Rect(8, 6, 2, 2)).setTo(255);
  CHECK(same(r.output<cv::Mat>("mask", 3), expected));
}

TEST_CASE("extract.foreground node: mog2 finds an object on a static background") {
  const mxr::Registry reg = extract_registry();
  cv::Mat bg(60, 80, CV_8UC3);
  cv::RNG rng(3);
  rng.fill(bg, cv::RNG::UNIFORM, 60, 200);
  mxr::NodeRunner r(reg, "extract.foreground", {{"method", "mog2"}, {"detect_shadows", false}});
  for (int i = 0; i < 30; ++i) r.push("image", bg, i);
  cv::Mat img = bg.clone();
  const cv::Rect object(20, 20, 16, 16);
  img(object).setTo(cv::Scalar(255, 255, 255));
  r.push("image", img, 30);
  r.run();
  const cv::Mat& mask = r.output<cv::Mat>("mask", 30);
  CHECK(cv::countNonZero(mask(object)) == object.area());
  CHECK(cv::countNonZero(mask) == object.area());
}

TEST_CASE("extract.foreground node: errors") {
  const mxr::Registry reg = extract_registry();
  mxr::NodeRunner none(reg, "extract.foreground");
  none.push("image", cv::Mat(4, 4, CV_8UC3, kBackground), 1);
  CHECK_THROWS_AS(none.run(), mxr::Error);  // no background from anywhere

  mxr::NodeRunner sizes(reg, "extract.foreground");
  sizes.push("background", cv::Mat(4, 5, CV_8UC3, kBackground), 0);
  sizes.push("image", cv::Mat(4, 4, CV_8UC3, kBackground), 1);
  CHECK_THROWS_AS(sizes.run(), mxr::Error);

  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.foreground", {{"background", "no/such/file.png"}}),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.foreground", {{"method", "vibe"}}), mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "extract.foreground", {{"learn_rate", 2}}), mxr::Error);
}
