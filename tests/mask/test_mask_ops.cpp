#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "nodes/mask/mask_ops.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"

namespace {

mxr::Registry mask_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_mask_nodes(r);
  return r;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

}  // namespace

TEST_CASE("mask_in_range: inclusive bounds, NaN and negatives never in range") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const cv::Mat d = (cv::Mat_<float>(1, 7) << 10.f, 39.99f, 40.f, 52.5f, 64.f, nan, -1.f);
  cv::Mat mask;
  mxr::mask_in_range(d, 40.f, 64.f, mask);
  const cv::Mat expected = (cv::Mat_<std::uint8_t>(1, 7) << 0, 0, 255, 255, 255, 0, 0);
  CHECK(same(mask, expected));
  CHECK_THROWS_AS(mxr::mask_in_range(cv::Mat(2, 2, CV_8UC1, cv::Scalar(0)), 0, 1, mask),
                  mxr::Error);
}

TEST_CASE("mask.and, mask.or, mask.not nodes") {
  const mxr::Registry reg = mask_registry();
  const cv::Mat a = (cv::Mat_<std::uint8_t>(1, 4) << 0, 255, 0, 255);
  const cv::Mat b = (cv::Mat_<std::uint8_t>(1, 4) << 0, 0, 255, 255);
  mxr::NodeRunner both(reg, "mask.and");
  both.push("a", a, 1);
  both.push("b", b, 1);
  both.run();
  CHECK(same(both.output<cv::Mat>("mask", 0), (cv::Mat_<std::uint8_t>(1, 4) << 0, 0, 0, 255)));
  mxr::NodeRunner either(reg, "mask.or");
  either.push("a", a, 1);
  either.push("b", b, 1);
  either.run();
  CHECK(same(either.output<cv::Mat>("mask", 0), (cv::Mat_<std::uint8_t>(1, 4) << 0, 255, 255, 255)));
  mxr::NodeRunner invert(reg, "mask.not");
  invert.push("mask", a, 1);
  invert.run();
  CHECK(same(invert.output<cv::Mat>("mask", 0), (cv::Mat_<std::uint8_t>(1, 4) << 255, 0, 255, 0)));

  mxr::NodeRunner sizes(reg, "mask.and");
  sizes.push("a", a, 1);
  sizes.push("b", cv::Mat(1, 5, CV_8UC1, cv::Scalar(0)), 1);
  CHECK_THROWS_AS(sizes.run(), mxr::Error);
  mxr::NodeRunner types(reg, "mask.or");
  types.push("a", a, 1);
  types.push("b", cv::Mat(1, 4, CV_32FC1, cv::Scalar(0)), 1);
  CHECK_THROWS_AS(types.run(), mxr::Error);
}

TEST_CASE("mask.in_range node") {
  const mxr::Registry reg = mask_registry();
  mxr::NodeRunner r(reg, "mask.in_range", {{"min", 1.5}, {"max", 2.5}});
  r.push("disparity", cv::Mat((cv::Mat_<float>(1, 3) << 1.f, 2.f, 3.f)), 1);
  r.run();
  CHECK(same(r.output<cv::Mat>("mask", 0), (cv::Mat_<std::uint8_t>(1, 3) << 0, 255, 0)));
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "mask.in_range", {{"min", 3}, {"max", 2}}), mxr::Error);
}
