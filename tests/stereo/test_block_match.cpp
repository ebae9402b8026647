// mxr's SAD block matcher on synthetic pairs with exact disparity, against a brute-force
// reference, and on bad input.
#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include "nodes/stereo/block_match.hpp"
#include "runtime/error.hpp"
#include "tests/stereo/synthetic.hpp"

using mxr::stereo::BlockMatcher;
using mxr::stereo::BlockMatchParams;
using mxr::stereo::Prefilter;
using mxr::stereo::Simd;
using mxr::stereo::Subpixel;

namespace {

// Pixels at least `margin` from the image edges and right of the search range.
cv::Mat interior(cv::Size size, const BlockMatchParams& p, int margin) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  const int x0 = p.min_disparity + p.num_disparities - 1 + margin;
  m(cv::Rect(x0, margin, size.width - x0 - margin, size.height - 2 * margin)).setTo(255);
  return m;
}

// Same NaNs, same values.
bool identical(const cv::Mat& a, const cv::Mat& b) {
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      const float u = a.at<float>(y, x), v = b.at<float>(y, x);
      if (std::isnan(u) != std::isnan(v) || (!std::isnan(u) && u != v)) return false;
    }
  return true;
}

// Winner-takes-all over plain window SADs, lowest disparity on ties.
cv::Mat brute_force(const cv::Mat& l, const cv::Mat& r, int ndisp, int mind, int block) {
  const int h = block / 2;
  cv::Mat out(l.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int y = h; y < l.rows - h; ++y)
    for (int x = std::max(h, h + mind + ndisp - 1); x <= std::min(l.cols - 1 - h, l.cols - 1 - h + mind); ++x) {
      long best = -1;
      int bd = 0;
      for (int d = 0; d < ndisp; ++d) {
        long s = 0;
        for (int dy = -h; dy <= h; ++dy)
          for (int dx = -h; dx <= h; ++dx)
            s += std::abs(int(l.at<std::uint8_t>(y + dy, x + dx)) -
                          int(r.at<std::uint8_t>(y + dy, x + dx - mind - d)));
        if (best < 0 || s < best) best = s, bd = d;
      }
      out.at<float>(y, x) = static_cast<float>(mind + bd);
    }
  return out;
}

BlockMatchParams plain(int ndisp, int mind, int block) {
  BlockMatchParams p;
  p.num_disparities = ndisp;
  p.min_disparity = mind;
  p.block_size = block;
  p.prefilter = Prefilter::None;
  p.texture_threshold = 0;
  p.uniqueness_ratio = 0;
  p.subpixel = mxr::stereo::Subpixel::None;
  return p;
}

std::vector<Simd> simds() {
  std::vector<Simd> s{Simd::Baseline};
  if (__builtin_cpu_supports("avx2")) s.push_back(Simd::Avx2);
  if (__builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl")) s.push_back(Simd::Avx512);
  return s;
}

}  // namespace

TEST_CASE("block_match: running sums equal brute-force SAD, every instruction set and cost width") {
  const auto scene = mxr::test::planes_with_patch({120, 60}, 5, 13, {60, 15, 30, 25});
  // 9x9 uses 16-bit costs, 17x17 with no prefilter needs 32-bit ones.
  for (int ndisp : {16, 32})  // 32: the AVX-512 loops (multiples of 32 only)
    for (int block : {5, 9, 17})
      for (int mind : {0, -3, 4}) {
        const cv::Mat expected = brute_force(scene.left, scene.right, ndisp, mind, block);
        for (Simd simd : simds())
          for (int threads : {1, 3}) {
            CAPTURE(ndisp);
            CAPTURE(block);
            CAPTURE(mind);
            CAPTURE(mxr::stereo::to_string(simd));
            CAPTURE(threads);
            BlockMatchParams p = plain(ndisp, mind, block);
            p.threads = threads;
            BlockMatcher m(p, simd);
            cv::Mat disp;
            m.compute(scene.left, scene.right, disp);
            CHECK(identical(disp, expected));
          }
      }
}

TEST_CASE("block_match: every instruction set gives the same map with all postfilters on") {
  const auto scene = mxr::test::planes_with_patch({320, 240}, 9, 33, {150, 60, 90, 100});
  for (int ndisp : {48, 64}) {
    BlockMatchParams p;
    p.num_disparities = ndisp;
    p.lr_check = 1;
    p.speckle_window = 50;
    p.speckle_range = 1;
    cv::Mat expected;
    BlockMatcher(p, Simd::Baseline).compute(scene.left, scene.right, expected);
    for (Simd simd : simds()) {
      CAPTURE(ndisp);
      CAPTURE(mxr::stereo::to_string(simd));
      cv::Mat disp;
      BlockMatcher(p, simd).compute(scene.left, scene.right, disp);
      CHECK(identical(disp, expected));
    }
  }
}

TEST_CASE("block_match: every instruction set gives the same map on a random pair") {
  // Noise has near-ties between disparities everywhere, so the lowest-index rule, the
  // uniqueness and texture thresholds and the sub-pixel fit all decide somewhere.
  cv::RNG rng(4);
  cv::Mat left(90, 203, CV_8UC1), noise(90, 203, CV_8UC1), right;
  rng.fill(left, cv::RNG::UNIFORM, 0, 256);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 24);
  cv::Mat shifted = cv::Mat::zeros(left.size(), CV_8UC1);
  left.colRange(11, left.cols).copyTo(shifted.colRange(0, left.cols - 11));
  cv::add(shifted, noise, right);
  for (Prefilter pf : {Prefilter::NormalizedResponse, Prefilter::XSobel, Prefilter::None})
    for (int block : {5, 9, 21})
      for (int ndisp : {32, 48, 64})
        for (Subpixel fit : {Subpixel::Equiangular, Subpixel::Parabola, Subpixel::None}) {
          BlockMatchParams p;
          p.prefilter = pf;
          p.block_size = block;
          p.num_disparities = ndisp;
          p.min_disparity = -5;
          p.subpixel = fit;
          p.lr_check = fit == Subpixel::None ? -1 : 1;
          p.uniqueness_ratio = fit == Subpixel::Parabola ? 0 : 5;
          p.speckle_window = fit == Subpixel::Equiangular ? 20 : 0;
          p.speckle_range = 2;
          cv::Mat expected;
          BlockMatcher(p, Simd::Baseline).compute(left, right, expected);
          REQUIRE(cv::countNonZero(mxr::test::valid(expected)) > 0);
          for (Simd simd : simds())
            for (int threads : {1, 2}) {
              CAPTURE(static_cast<int>(pf));
              CAPTURE(block);
              CAPTURE(ndisp);
              CAPTURE(static_cast<int>(fit));
              CAPTURE(mxr::stereo::to_string(simd));
              CAPTURE(threads);
              p.threads = threads;
              cv::Mat disp;
              BlockMatcher(p, simd).compute(left, right, disp);
              CHECK(identical(disp, expected));
            }
        }
}

TEST_CASE("block_match: fronto-parallel planes with an occluding patch, >= 99% within 1 px") {
  const cv::Rect patch(150, 60, 90, 100);
  const auto scene = mxr::test::planes_with_patch({320, 240}, 9, 27, patch);
  for (Prefilter pf : {Prefilter::NormalizedResponse, Prefilter::XSobel, Prefilter::None})
    for (int block : {9, 15}) {
      BlockMatchParams p;
      p.num_disparities = 48;
      p.block_size = block;
      p.prefilter = pf;
      BlockMatcher m(p);
      cv::Mat disp;
      m.compute(scene.left, scene.right, disp);
      // Textured interior: away from the borders, from the patch's edges by half a
      // window, and from the occluded band.
      cv::Mat where = interior(disp.size(), p, block / 2);
      cv::Mat edges = cv::Mat::zeros(disp.size(), CV_8UC1);
      cv::rectangle(edges, patch, cv::Scalar(255), block);
      where.setTo(0, edges);
      cv::Mat occ;
      cv::dilate(scene.occluded, occ, cv::Mat::ones(1, block, CV_8UC1));
      where.setTo(0, occ);
      const auto a = mxr::test::agreement(disp, scene.disparity, where, 1.0);
      CAPTURE(static_cast<int>(pf));
      CAPTURE(block);
      CHECK(a.pixels > 30000);
      CHECK(a.within >= 0.99);
    }
}

TEST_CASE("block_match: subpixel error on a slanted plane below 0.25 px") {
  const auto scene = mxr::test::slanted_plane({320, 240}, 12, 0.05, 0.02);
  BlockMatchParams p;
  p.num_disparities = 48;
  p.block_size = 9;
  auto error = [&](mxr::stereo::Subpixel fit) {
    p.subpixel = fit;
    cv::Mat disp;
    BlockMatcher(p).compute(scene.left, scene.right, disp);
    const auto a = mxr::test::agreement(disp, scene.disparity, interior(disp.size(), p, 4), 1.0);
    CHECK(a.within >= 0.99);
    return a.mean_abs_error;
  };
  const double whole = error(mxr::stereo::Subpixel::None);
  const double equiangular = error(mxr::stereo::Subpixel::Equiangular);
  const double parabola = error(mxr::stereo::Subpixel::Parabola);
  MESSAGE("mean |error| px: integer " << whole << ", equiangular " << equiangular << ", parabola " << parabola);
  CHECK(equiangular < 0.25);
  CHECK(parabola < 0.25);
  // Integer disparities are off by 0.25 px on average on a plane like this.
  CHECK(whole > 0.2);
  CHECK(equiangular < whole);
  CHECK(parabola < whole);
}

TEST_CASE("block_match: texture and uniqueness thresholds reject flat regions") {
  auto scene = mxr::test::planes_with_patch({320, 240}, 9, 9, {0, 0, 0, 0});
  const cv::Rect flat(160, 80, 80, 80);
  scene.left(flat).setTo(100);
  scene.right(flat - cv::Point(9, 0)).setTo(100);
  const cv::Rect inside(flat.x + 8, flat.y + 8, flat.width - 16, flat.height - 16);
  BlockMatchParams p;
  p.num_disparities = 32;
  for (bool texture : {true, false}) {
    p.texture_threshold = texture ? 10 : 0;
    p.uniqueness_ratio = texture ? 0 : 15;
    cv::Mat disp;
    BlockMatcher(p).compute(scene.left, scene.right, disp);
    CAPTURE(texture);
    CHECK(cv::countNonZero(mxr::test::valid(disp(inside))) == 0);
    // Textured pixels still match.
    cv::Mat where = interior(disp.size(), p, 4);
    where(cv::Rect(flat.x - 30, flat.y - 8, flat.width + 38, flat.height + 16)).setTo(0);
    CHECK(mxr::test::agreement(disp, scene.disparity, where, 1.0).within >= 0.99);
  }
  // With neither, the flat region gets (arbitrary) disparities: the checks above can fail.
  p.texture_threshold = 0;
  p.uniqueness_ratio = 0;
  cv::Mat disp;
  BlockMatcher(p).compute(scene.left, scene.right, disp);
  CHECK(cv::countNonZero(mxr::test::valid(disp(inside))) == inside.area());
}

TEST_CASE("block_match: the left-right check marks occluded pixels invalid") {
  const cv::Rect patch(150, 60, 90, 100);
  const auto scene = mxr::test::planes_with_patch({320, 240}, 9, 33, patch);
  BlockMatchParams p;
  p.num_disparities = 48;
  p.uniqueness_ratio = 0;
  // The occluded band left of the patch, shrunk by half a window on each side.
  cv::Mat band = cv::Mat::zeros(scene.occluded.size(), CV_8UC1);
  cv::erode(scene.occluded, band, cv::Mat::ones(9, 9, CV_8UC1));
  const int occluded = cv::countNonZero(band);
  REQUIRE(occluded > 1000);
  auto invalid_share = [&](const cv::Mat& disp) {
    return double(cv::countNonZero(~mxr::test::valid(disp) & band)) / occluded;
  };
  cv::Mat with, without;
  BlockMatcher(p).compute(scene.left, scene.right, without);
  p.lr_check = 1;
  BlockMatcher(p).compute(scene.left, scene.right, with);
  CHECK(invalid_share(without) < 0.5);
  CHECK(invalid_share(with) > 0.9);
  // Visible pixels survive the check.
  cv::Mat where = interior(with.size(), p, 4);
  cv::Mat edges = cv::Mat::zeros(with.size(), CV_8UC1);
  cv::rectangle(edges, patch, cv::Scalar(255), 9);
  where.setTo(0, edges);
  cv::Mat occ;
  cv::dilate(scene.occluded, occ, cv::Mat::ones(1, 9, CV_8UC1));
  where.setTo(0, occ);
  CHECK(mxr::test::agreement(with, scene.disparity, where, 1.0).within >= 0.99);
}

TEST_CASE("block_match: speckle filter removes small blobs of wrong disparity") {
  auto scene = mxr::test::planes_with_patch({320, 240}, 9, 9, {0, 0, 0, 0});
  // A small patch that matches at another disparity: the left sees there what the right
  // sees 25 px to the left.
  const cv::Rect blob(200, 100, 14, 14);
  scene.right(blob - cv::Point(25, 0)).copyTo(scene.left(blob));
  BlockMatchParams p;
  p.prefilter = Prefilter::None;
  p.num_disparities = 32;
  p.block_size = 5;
  p.uniqueness_ratio = 0;
  p.subpixel = mxr::stereo::Subpixel::None;
  cv::Mat before, after;
  BlockMatcher(p).compute(scene.left, scene.right, before);
  const cv::Rect core(blob.x + 4, blob.y + 4, 6, 6);
  REQUIRE(cv::countNonZero(before(core) == 25) == core.area());
  p.speckle_window = 200;
  p.speckle_range = 2;
  BlockMatcher(p).compute(scene.left, scene.right, after);
  CHECK(cv::countNonZero(mxr::test::valid(after(core))) == 0);
  CHECK(cv::countNonZero(after(cv::Rect(60, 20, 100, 50)) == 9) == 5000);
}

TEST_CASE("block_match: bad params and bad input are errors, not crashes") {
  BlockMatchParams p;
  p.num_disparities = 60;
  CHECK(mxr::stereo::check(p).find("multiple of 16") != std::string::npos);
  CHECK_THROWS_AS(BlockMatcher{p}, mxr::Error);
  p.num_disparities = 64;
  p.block_size = 8;
  CHECK(mxr::stereo::check(p).find("odd") != std::string::npos);
  p.block_size = 9;
  CHECK(mxr::stereo::check(p).empty());
  BlockMatcher m(p);
  cv::Mat disp;
  CHECK_THROWS_AS(m.compute(cv::Mat(240, 320, CV_8UC1), cv::Mat(240, 318, CV_8UC1), disp), mxr::Error);
  CHECK_THROWS_AS(m.compute(cv::Mat(240, 320, CV_16UC1), cv::Mat(240, 320, CV_16UC1), disp), mxr::Error);
  // Smaller than the window and search range: no result anywhere, no crash.
  cv::Mat tiny(6, 40, CV_8UC1, cv::Scalar(7));
  m.compute(tiny, tiny, disp);
  CHECK(cv::countNonZero(mxr::test::valid(disp)) == 0);
}
