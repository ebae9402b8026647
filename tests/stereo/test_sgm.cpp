// mxr's semi-global matcher on synthetic pairs with exact disparity, and on bad input.
#include <doctest/doctest.h>

#include <array>
#include <climits>
#include <opencv2/imgproc.hpp>

#include "nodes/stereo/sgm.hpp"
#include "runtime/error.hpp"
#include "tests/stereo/synthetic.hpp"

using mxr::stereo::HoleFill;
using mxr::stereo::SemiGlobalMatcher;
using mxr::stereo::SgmParams;
using mxr::stereo::Simd;
using mxr::stereo::Subpixel;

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


// Semi-global matching as Hirschmueller 2008 writes it, one path at a time over a cost
// volume, in int: census 9x7 (replicated border, bit set where the neighbour is darker),
// Hamming cost (the maximum where the right pixel is outside), L_r(p, d) = C + min(L_r(p-r,
// d), L_r(p-r, d+-1) + P1, min_k L_r(p-r, k) + P2') - min_k L_r(p-r, k), P2' = max(P1 + 1,
// P2 * g / (g + |I(p) - I(p-r)|)); winner with uniqueness and sub-pixel fit; the right
// view's winners from the same sums; left-right check. No postfilters.
cv::Mat reference_sgm(const cv::Mat& left, const cv::Mat& right, const SgmParams& p) {
  const int w = left.cols, h = left.rows, n = p.num_disparities;
  auto census = [&](const cv::Mat& img) {
    std::vector<std::uint64_t> c(std::size_t(w) * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        std::uint64_t bits = 0;
        const int centre = img.at<std::uint8_t>(y, x);
        for (int dy = -3; dy <= 3; ++dy)
          for (int dx = -4; dx <= 4; ++dx) {
            if (dx == 0 && dy == 0) continue;
            const int v = img.at<std::uint8_t>(std::clamp(y + dy, 0, h - 1), std::clamp(x + dx, 0, w - 1));
            bits = bits << 1 | std::uint64_t(v < centre);
          }
        c[std::size_t(y) * w + x] = bits;
      }
    return c;
  };
  const auto cl = census(left), cr = census(right);
  const auto at = [&](int x, int y, int d) { return (std::size_t(y) * w + x) * n + d; };
  std::vector<int> cost(std::size_t(w) * h * n), sum(cost.size(), 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int d = 0; d < n; ++d) {
        const int xr = x - p.min_disparity - d;
        cost[at(x, y, d)] = xr < 0 || xr >= w ? 63
                                              : __builtin_popcountll(cl[std::size_t(y) * w + x] ^
                                                                     cr[std::size_t(y) * w + xr]);
      }
  const int dirs[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {-1, 1}, {1, -1}};
  std::vector<int> path(cost.size());
  for (int r = 0; r < p.paths; ++r) {
    const int dx = dirs[r][0], dy = dirs[r][1];
    // Visit pixels so that p - r always comes first.
    for (int yi = 0; yi < h; ++yi)
      for (int xi = 0; xi < w; ++xi) {
        const int y = dy >= 0 ? yi : h - 1 - yi, x = dx >= 0 ? xi : w - 1 - xi;
        const int px = x - dx, py = y - dy;
        const bool start = px < 0 || px >= w || py < 0 || py >= h;
        int m = INT_MAX;
        if (!start)
          for (int d = 0; d < n; ++d) m = std::min(m, path[at(px, py, d)]);
        const int step = start ? 0 : std::abs(left.at<std::uint8_t>(y, x) - left.at<std::uint8_t>(py, px));
        const int p2 = p.p2_gradient == 0 ? p.p2 : std::max(p.p1 + 1, p.p2 * p.p2_gradient / (p.p2_gradient + step));
        for (int d = 0; d < n; ++d) {
          int v = cost[at(x, y, d)];
          if (!start) {
            int best = std::min(path[at(px, py, d)], m + p2);
            if (d > 0) best = std::min(best, path[at(px, py, d - 1)] + p.p1);
            if (d < n - 1) best = std::min(best, path[at(px, py, d + 1)] + p.p1);
            v += best - m;
          }
          path[at(x, y, d)] = v;
          sum[at(x, y, d)] += v;
        }
      }
  }
  cv::Mat out(h, w, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int y = 0; y < h; ++y) {
    std::vector<int> best(w, -1), right_best(w, -1), right_cost(w, INT_MAX);
    for (int x = 0; x < w; ++x)
      for (int d = 0; d < n; ++d) {
        const int xr = x - p.min_disparity - d;
        if (xr >= 0 && xr < w && sum[at(x, y, d)] < right_cost[xr]) {
          right_cost[xr] = sum[at(x, y, d)];
          right_best[xr] = d;
        }
      }
    for (int x = 0; x < w; ++x) {
      const int* s = &sum[at(x, y, 0)];
      const int bd = int(std::min_element(s, s + n) - s), bc = s[bd];
      bool unique = true;
      if (p.uniqueness_ratio > 0)
        for (int d = 0; d < n; ++d)
          if (std::abs(d - bd) > 1 && s[d] <= bc + bc * p.uniqueness_ratio / 100) unique = false;
      if (!unique) continue;
      if (p.lr_check >= 0) {
        const int xr = x - p.min_disparity - bd;
        if (xr < 0 || xr >= w || std::abs(right_best[xr] - bd) > p.lr_check) continue;
      }
      float shift = 0;
      if (p.subpixel != Subpixel::None && bd > 0 && bd < n - 1) {
        const float cm = s[bd - 1], c = s[bd], cp = s[bd + 1];
        const float denom = p.subpixel == Subpixel::Parabola ? 2 * (cm - 2 * c + cp) : 2 * (std::max(cm, cp) - c);
        if (denom > 0) shift = (cm - cp) / denom;
      }
      out.at<float>(y, x) = std::lround((p.min_disparity + bd + shift) * 16) / 16.0f;
    }
  }
  return out;
}

std::vector<Simd> simds() {
  std::vector<Simd> s{Simd::Baseline};
  if (__builtin_cpu_supports("avx2")) s.push_back(Simd::Avx2);
  if (__builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512bitalg")) s.push_back(Simd::Avx512);
  return s;
}
}  // namespace

TEST_CASE("sgm: equals the plain one-path-at-a-time reference, every instruction set and thread count") {
  // A noisy shifted pair (near-ties everywhere, so tie rules, uniqueness and the fit all
  // decide somewhere) and the planes scene, cropped small.
  cv::RNG rng(7);
  cv::Mat noisy(37, 151, CV_8UC1), noise(37, 151, CV_8UC1), shifted = cv::Mat::zeros(37, 151, CV_8UC1), right;
  rng.fill(noisy, cv::RNG::UNIFORM, 0, 256);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 40);
  noisy.colRange(9, noisy.cols).copyTo(shifted.colRange(0, noisy.cols - 9));
  cv::add(shifted, noise, right);
  const auto planes = mxr::test::planes_with_patch({140, 50}, 6, 21, {70, 10, 40, 30});
  struct Case {
    const cv::Mat *left, *right;
    int num_disparities, min_disparity, paths, p2_gradient, uniqueness_ratio, lr_check;
    Subpixel subpixel;
    int p2 = 100;
  };
  // AVX-512 sweeps n a multiple of 64 in 8-bit lanes when P2 <= 192, else in 16-bit lanes.
  const Case cases[] = {
      {&noisy, &right, 32, 0, 8, 8, 5, 1, Subpixel::Parabola},
      {&noisy, &right, 16, 4, 4, 0, 0, 0, Subpixel::Equiangular},
      {&noisy, &right, 48, -7, 8, 3, 10, -1, Subpixel::None},
      {&noisy, &right, 64, -3, 8, 8, 5, 2, Subpixel::Parabola},
      {&noisy, &right, 128, -60, 8, 8, 5, 1, Subpixel::Parabola, 192},
      {&noisy, &right, 64, 0, 8, 0, 5, 1, Subpixel::Parabola, 193},
      {&planes.left, &planes.right, 32, 0, 8, 8, 5, 1, Subpixel::Parabola},
      {&planes.left, &planes.right, 64, -20, 4, 8, 15, 1, Subpixel::Equiangular},
      {&planes.left, &planes.right, 128, -40, 4, 0, 15, 1, Subpixel::Parabola, 150},
  };
  for (const Case& c : cases) {
    SgmParams p;
    p.num_disparities = c.num_disparities;
    p.min_disparity = c.min_disparity;
    p.paths = c.paths;
    p.p2_gradient = c.p2_gradient;
    p.uniqueness_ratio = c.uniqueness_ratio;
    p.lr_check = c.lr_check;
    p.subpixel = c.subpixel;
    p.p2 = c.p2;
    p.speckle_window = 0;
    p.fill = HoleFill::None;
    p.median = false;
    const cv::Mat expected = reference_sgm(*c.left, *c.right, p);
    REQUIRE(cv::countNonZero(mxr::test::valid(expected)) > 0);
    for (Simd simd : simds())
      for (int threads : {1, 2}) {
        CAPTURE(c.num_disparities);
        CAPTURE(c.min_disparity);
        CAPTURE(c.paths);
        CAPTURE(c.p2);
        CAPTURE(mxr::stereo::to_string(simd));
        CAPTURE(threads);
        p.threads = threads;
        SemiGlobalMatcher m(p, simd);
        cv::Mat disp;
        m.compute(*c.left, *c.right, disp);
        CHECK(identical(disp, expected));
        m.compute(*c.left, *c.right, disp);  // buffers kept from the first frame
        CHECK(identical(disp, expected));
      }
  }
}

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
