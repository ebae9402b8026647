// mxr's speckle filter against cv::filterSpeckles, whose rule it follows.
#include <doctest/doctest.h>

#include <opencv2/calib3d.hpp>

#include "nodes/stereo/block_match.hpp"
#include "nodes/stereo/speckle.hpp"
#include "runtime/error.hpp"
#include "tests/stereo/synthetic.hpp"

namespace {

constexpr std::int16_t kInvalid = -32768;

// `holes` of every 256 pixels invalid, the rest in 0 .. range - 1: regions of every shape
// and size, joined through every kind of step.
cv::Mat random_map(cv::Size size, int range, int holes, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat map(size, CV_16SC1), hole(size, CV_8UC1);
  rng.fill(map, cv::RNG::UNIFORM, 0, range);
  rng.fill(hole, cv::RNG::UNIFORM, 0, 256);
  map.setTo(kInvalid, hole < holes);
  return map;
}

bool same(const cv::Mat& a, const cv::Mat& b) { return cv::countNonZero(a != b) == 0; }

}  // namespace

TEST_CASE("speckle filter: the same result as cv::filterSpeckles on random maps") {
  mxr::stereo::SpeckleFilter filter;
  cv::Mat buffer;
  std::uint64_t seed = 1;
  for (cv::Size size : {cv::Size(1, 1), cv::Size(7, 1), cv::Size(1, 9), cv::Size(67, 45), cv::Size(160, 120)})
    for (int range : {2, 6, 40})
      for (int holes : {0, 30, 120, 256})
        for (int max_diff : {0, 1, 3})
          for (int max_size : {0, 1, 5, 60}) {
            CAPTURE(size);
            CAPTURE(range);
            CAPTURE(holes);
            CAPTURE(max_diff);
            CAPTURE(max_size);
            const cv::Mat map = random_map(size, range, holes, seed++);
            cv::Mat expected = map.clone(), mine = map.clone();
            cv::filterSpeckles(expected, kInvalid, max_size, max_diff, buffer);
            filter.apply(mine, kInvalid, max_size, max_diff);
            CHECK(same(mine, expected));
          }
}

TEST_CASE("speckle filter: the same result as cv::filterSpeckles on a block matcher's map") {
  // Planes at 9 and 33 px in 1/16 px: large regions, broken up where the matcher fails.
  const auto scene = mxr::test::planes_with_patch({320, 240}, 9, 33, {150, 60, 90, 100});
  mxr::stereo::BlockMatchParams p;
  p.num_disparities = 48;
  p.uniqueness_ratio = 0;
  p.texture_threshold = 0;
  cv::Mat disparity, map;
  mxr::stereo::BlockMatcher(p).compute(scene.left, scene.right, disparity);
  disparity.convertTo(map, CV_16S, 16);
  map.setTo(kInvalid, ~mxr::test::valid(disparity));
  mxr::stereo::SpeckleFilter filter;
  cv::Mat buffer;
  for (int max_diff : {0, 16, 32})
    for (int max_size : {20, 100, 2000}) {
      CAPTURE(max_diff);
      CAPTURE(max_size);
      cv::Mat expected = map.clone(), mine = map.clone();
      cv::filterSpeckles(expected, kInvalid, max_size, max_diff, buffer);
      filter.apply(mine, kInvalid, max_size, max_diff);
      CHECK(same(mine, expected));
      CHECK(cv::countNonZero(mine != map) > 0);  // something was removed
    }
  cv::Mat wrong(4, 4, CV_32FC1);
  CHECK_THROWS_AS(filter.apply(wrong, kInvalid, 10, 1), mxr::Error);
}
