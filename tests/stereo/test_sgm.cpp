// mxr's semi-global matcher on synthetic pairs with exact disparity, and on bad input.
#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "nodes/stereo/sgm.hpp"
#include "runtime/error.hpp"
#include "tests/stereo/synthetic.hpp"

using mxr::stereo::HoleFill;
using mxr::stereo::SemiGlobalMatcher;
using mxr::stereo::SgmParams;

namespace {

const cv::Rect kPatch(150, 60, 90, 100);

const mxr::test::StereoPair& scene() {
  static const auto s = mxr::test::planes_with_patch({320, 240}, 9, 33, kPatch);
  return s;
}

cv::Mat run(const SgmParams& p, const mxr::test::StereoPair& s = scene()) {
  cv::Mat disp;
  SemiGlobalMatcher(p).compute(s.left, s.right, disp);
  return disp;
}

// Pixels seen by both cameras, right of the search range, `margin` px from the patch's
// edges and the occluded band.
cv::Mat visible(const SgmParams& p, int margin) {
  const cv::Size size = scene().left.size();
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  const int x0 = p.min_disparity + p.num_disparities;
  m(cv::Rect(x0, 0, size.width - x0, size.height)).setTo(255);
  cv::rectangle(m, kPatch, cv::Scalar(0), 2 * margin + 1);
  cv::Mat occ;
  cv::dilate(scene().occluded, occ, cv::Mat::ones(1, 2 * margin + 1, CV_8UC1));
  m.setTo(0, occ);
  return m;
}

bool identical(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat na = mxr::test::valid(a), nb = mxr::test::valid(b);
  if (cv::countNonZero(na != nb) != 0) return false;
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  diff.setTo(0, ~na);
  return cv::countNonZero(diff) == 0;
}

}  // namespace

TEST_CASE("sgm: fronto-parallel planes with an occluding patch, >= 99% within 1 px") {
  for (int paths : {8, 4}) {
    SgmParams p;
    p.num_disparities = 48;
    p.paths = paths;
    const cv::Mat disp = run(p);
    const auto a = mxr::test::agreement(disp, scene().disparity, visible(p, 2), 1.0);
    CAPTURE(paths);
    CHECK(a.pixels > 40000);
    CHECK(a.within >= 0.99);
    // Two threads sweep the two directions at once: the same sums, the same map.
    p.threads = 2;
    CHECK(identical(run(p), disp));
  }
}

TEST_CASE("sgm: occluded pixels fail the left-right check, and filling gives them the background") {
  cv::Mat band;
  cv::erode(scene().occluded, band, cv::Mat::ones(3, 3, CV_8UC1));
  const int occluded = cv::countNonZero(band);
  REQUIRE(occluded > 2000);
  SgmParams p;
  p.num_disparities = 48;
  p.fill = HoleFill::None;
  p.median = false;
  const cv::Mat holes = run(p);
  CHECK(cv::countNonZero(~mxr::test::valid(holes) & band) > 0.9 * occluded);
  // Without the check (nor uniqueness, nor speckle removal) the band is matched to
  // something: the count above can fail.
  p.lr_check = -1;
  p.uniqueness_ratio = 0;
  p.speckle_window = 0;
  CHECK(cv::countNonZero(~mxr::test::valid(run(p)) & band) < 0.1 * occluded);

  // Filled: the occluded band belongs to the background plane (disparity 9), not the patch.
  p = SgmParams{};
  p.num_disparities = 48;
  const cv::Mat filled = run(p);
  cv::Mat background(filled.size(), CV_32FC1, cv::Scalar(9));
  CHECK(mxr::test::agreement(filled, background, band, 1.0).within > 0.95);
  CHECK(cv::countNonZero(mxr::test::valid(filled)) == filled.total());
}

TEST_CASE("sgm: subpixel error on a slanted plane below 0.25 px") {
  const auto slanted = mxr::test::slanted_plane({320, 240}, 12, 0.05, 0.02);
  SgmParams p;
  p.num_disparities = 48;
  auto error = [&](mxr::stereo::Subpixel fit) {
    p.subpixel = fit;
    const cv::Mat disp = run(p, slanted);
    cv::Mat where = cv::Mat::zeros(disp.size(), CV_8UC1);
    where(cv::Rect(p.num_disparities, 4, disp.cols - p.num_disparities - 4, disp.rows - 8)).setTo(255);
    const auto a = mxr::test::agreement(disp, slanted.disparity, where, 1.0);
    CHECK(a.within >= 0.99);
    return a.mean_abs_error;
  };
  const double whole = error(mxr::stereo::Subpixel::None);
  const double parabola = error(mxr::stereo::Subpixel::Parabola);
  const double equiangular = error(mxr::stereo::Subpixel::Equiangular);
  MESSAGE("sgm mean |error| px: integer " << whole << ", parabola " << parabola << ", equiangular " << equiangular);
  CHECK(parabola < 0.25);
  CHECK(parabola < whole);
  CHECK(equiangular < whole);
}

TEST_CASE("sgm: bad params and bad input are errors, not crashes") {
  auto problem = [](auto change) {
    SgmParams p;
    change(p);
    return mxr::stereo::check(p);
  };
  CHECK(problem([](SgmParams& p) { p.num_disparities = 60; }) ==
        "num_disparities must be a multiple of 16 in 16..256 (got 60)");
  CHECK(problem([](SgmParams& p) { p.p2 = 5; }) ==
        "p2 must be larger than p1 (7) and at most 1000 (got 5)");
  CHECK(problem([](SgmParams& p) { p.paths = 6; }) == "paths must be 4 or 8 (got 6)");
  CHECK(problem([](SgmParams&) {}).empty());
  SgmParams bad;
  bad.uniqueness_ratio = 101;
  CHECK_THROWS_AS(SemiGlobalMatcher{bad}, mxr::Error);

  SemiGlobalMatcher m(SgmParams{});
  cv::Mat disp, small(100, 120, CV_8UC1, cv::Scalar(0)), other(100, 121, CV_8UC1, cv::Scalar(0));
  CHECK_THROWS_WITH_AS(m.compute(small, other, disp),
                       "semi-global matcher: left is 120x100 but right is 121x100", mxr::Error);
  cv::Mat wide(100, 120, CV_16UC1, cv::Scalar(0));
  CHECK_THROWS_AS(m.compute(wide, wide, disp), mxr::Error);
  // An image narrower than the search range is matched, not a crash.
  cv::Mat narrow(20, 30, CV_8UC1);
  cv::randu(narrow, 0, 255);
  m.compute(narrow, narrow, disp);
  CHECK(disp.size() == narrow.size());
}
