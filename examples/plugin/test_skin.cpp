// skin.ycrcb through NodeRunner, as mxr's own node tests do: synthetic frames with exact
// expected masks; and the built plugin, loaded as graphrun loads it.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <vector>

#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"
#include "runtime/plugin.hpp"
#include "skin.hpp"

namespace {

// mxr's port types (image.bgr8, mask) and node types, and this plugin's node.
mxr::Registry registry_with_skin() {
  mxr::Registry r;
  mxr::register_all(r);
  r.add<mxr_skin::SkinClassifier>();
  return r;
}

struct Patch {
  cv::Vec3b bgr;
  bool skin;  // by Chai and Ngan's ranges, worked out by hand (Cr, Cb in the comments)
};

// Light, medium and dark skin, and colours that are not skin: grey, saturated orange,
// green, blue. Each is at least 5 away from a range edge in Cr or Cb.
const std::vector<Patch> kPatches{
    {{140, 172, 224}, true},   // Cr 157, Cb 103
    {{66, 134, 198}, true},    // Cr 165, Cb 83
    {{36, 85, 141}, true},     // Cr 160, Cb 94
    {{128, 128, 128}, false},  // Cr 128: no red
    {{35, 108, 255}, false},   // Cr 207: too red
    {{0, 200, 0}, false},      // Cr 44
    {{255, 0, 0}, false},      // Cb 255
};

// One 8x6 patch per colour, side by side, and the mask the ranges give.
void patches(cv::Mat& image, cv::Mat& expected) {
  image.create(6, 8 * static_cast<int>(kPatches.size()), CV_8UC3);
  expected.create(image.size(), CV_8UC1);
  for (std::size_t i = 0; i < kPatches.size(); ++i) {
    cv::Rect r(8 * static_cast<int>(i), 0, 8, 6);
    image(r).setTo(kPatches[i].bgr);
    expected(r).setTo(kPatches[i].skin ? 255 : 0);
  }
}

}  // namespace

TEST_CASE("skin.ycrcb: skin tones of every complexion in, grey, orange, green and blue out") {
  const mxr::Registry registry = registry_with_skin();
  cv::Mat image, expected;
  patches(image, expected);
  mxr::NodeRunner r(registry, "skin.ycrcb");
  r.push("image", image, 1);
  r.push("image", image, 2);
  r.run();
  REQUIRE(r.outputs("mask").size() == 2);
  for (int i = 0; i < 2; ++i) {
    const cv::Mat& mask = r.output<cv::Mat>("mask", i);
    REQUIRE(mask.type() == CV_8UC1);
    CHECK(cv::norm(mask, expected, cv::NORM_INF) == 0);
  }
}

TEST_CASE("skin.ycrcb: the ranges are params") {
  const mxr::Registry registry = registry_with_skin();
  cv::Mat image, expected;
  patches(image, expected);
  // Cr from 162: only the medium tone (Cr 165) stays skin.
  mxr::NodeRunner r(registry, "skin.ycrcb", {{"cr_min", 162}});
  r.push("image", image, 1);
  r.run();
  expected.setTo(0);
  expected(cv::Rect(8, 0, 8, 6)).setTo(255);
  CHECK(cv::norm(r.output<cv::Mat>("mask", 0), expected, cv::NORM_INF) == 0);
}

TEST_CASE("skin.ycrcb: an empty range (a rule across params) and a grey image are errors that say what") {
  const mxr::Registry registry = registry_with_skin();
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "skin.ycrcb", {{"cb_min", 120}, {"cb_max", 90}}),
                       doctest::Contains("/params/cb_max: must be >= cb_min (got 90, cb_min is 120)"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "skin.ycrcb", {{"cr_max", 300}}), doctest::Contains("cr_max"),
                       mxr::Error);
  mxr::NodeRunner r(registry, "skin.ycrcb");
  r.push("image", cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), 1);
  CHECK_THROWS_WITH_AS(r.run(), doctest::Contains("needs an 8-bit BGR image (CV_8UC3), got 1 channel(s)"), mxr::Error);
}

TEST_CASE("the plugin file registers skin.ycrcb, as graphrun loads it") {
  mxr::Registry registry;
  mxr::register_all(registry);
  mxr::load_plugin(registry, MXR_SKIN_PLUGIN);
  const mxr::NodeType* t = registry.find("skin.ycrcb");
  REQUIRE(t != nullptr);
  CHECK(t->origin == MXR_SKIN_PLUGIN);
  CHECK(t->spec.find_param("cr_min") != nullptr);
}
