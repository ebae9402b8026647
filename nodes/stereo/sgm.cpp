#include "nodes/stereo/sgm.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "nodes/band_pool.hpp"
#include "nodes/stereo/speckle.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

std::string check(const SgmParams& p) {
  if (std::string range = check_search_range(p.num_disparities, p.min_disparity); !range.empty())
    return range;
  if (p.p1 < 0 || p.p1 > 100)
    return "p1 must be in 0..100 (got " + std::to_string(p.p1) + ")";
  if (p.p2 <= p.p1 || p.p2 > 1000)
    return "p2 must be larger than p1 (" + std::to_string(p.p1) + ") and at most 1000 (got " +
           std::to_string(p.p2) + ")";
  if (p.p2_gradient < 0) return "p2_gradient must be >= 0";
  if (p.paths != 4 && p.paths != 8) return "paths must be 4 or 8 (got " + std::to_string(p.paths) + ")";
  if (p.uniqueness_ratio < 0 || p.uniqueness_ratio > 100)
    return "uniqueness_ratio must be in 0..100 (got " + std::to_string(p.uniqueness_ratio) + ")";
  if (p.speckle_window < 0 || p.speckle_range < 0)
    return "speckle_window and speckle_range must be >= 0";
  if (p.threads < 1 || p.threads > 64)
    return "threads must be in 1..64 (got " + std::to_string(p.threads) + ")";
  return "";
}

namespace {

constexpr int kCensusW = 9, kCensusH = 7;
constexpr std::uint8_t kMaxCost = kCensusW * kCensusH - 1;  // census bits
// Path costs stay below kMaxCost + P2 <= 1063, sums of 8 paths below 2^14: 16 bits hold both.
constexpr std::uint16_t kSentinel = 0x3fff;
constexpr std::int16_t kInvalid = std::numeric_limits<std::int16_t>::min();

enum Hole : std::uint8_t { kValid = 0, kOccluded = 1, kMismatch = 2 };

// 9x7 census: one bit per neighbour, set when the neighbour is darker than the centre.
// `mirror` stores each row right to left, so that the right-image candidates x - d of a
// left pixel lie at increasing addresses.
void census(const cv::Mat& grey, bool mirror, cv::Mat& padded, std::vector<std::uint64_t>& out) {
  cv::copyMakeBorder(grey, padded, kCensusH / 2, kCensusH / 2, kCensusW / 2, kCensusW / 2,
                     cv::BORDER_REPLICATE);
  const int w = grey.cols;
  out.assign(static_cast<std::size_t>(grey.rows) * w, 0);
  for (int y = 0; y < grey.rows; ++y) {
    std::uint64_t* c = out.data() + std::size_t(y) * w;
    const std::uint8_t* centre = padded.ptr<std::uint8_t>(y + kCensusH / 2) + kCensusW / 2;
    for (int dy = 0; dy < kCensusH; ++dy)
      for (int dx = 0; dx < kCensusW; ++dx) {
        if (dy == kCensusH / 2 && dx == kCensusW / 2) continue;
        const std::uint8_t* n = padded.ptr<std::uint8_t>(y + dy) + dx;
        for (int x = 0; x < w; ++x) c[x] = (c[x] << 1) | std::uint64_t(n[x] < centre[x]);
      }
    if (mirror) std::reverse(c, c + w);
  }
}

// The disparities d in [lo, hi] whose right pixel x - min_disparity - d is in the image.
struct Candidates {
  int lo, hi;
};
inline Candidates candidates(int x, int min_disparity, int n, int width) {
  return {std::max(0, x - min_disparity - width + 1), std::min(n - 1, x - min_disparity)};
}

// Bit count by halves (SWAR): the compiler vectorises it, where the baseline x86-64 has
// no popcnt instruction at all.
inline std::uint8_t bit_count(std::uint64_t v) {
  v = v - ((v >> 1) & 0x5555555555555555ull);
  v = (v & 0x3333333333333333ull) + ((v >> 2) & 0x3333333333333333ull);
  v = (v + (v >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return static_cast<std::uint8_t>((v * 0x0101010101010101ull) >> 56);
}

// C(x, y, d) = Hamming(census_L(x, y), census_R(x - min - d, y)), the census maximum where
// the right pixel is outside the image. right: mirrored rows.
[[gnu::target_clones("avx2", "default")]] void cost_rows(
    const std::uint64_t* left, const std::uint64_t* right, int width, int n, int min_disparity,
    int y0, int y1, std::uint8_t* cost) {
  for (int y = y0; y < y1; ++y) {
    const std::uint64_t* l = left + std::size_t(y) * width;
    const std::uint64_t* r = right + std::size_t(y) * width;
    for (int x = 0; x < width; ++x) {
      std::uint8_t* c = cost + (std::size_t(y) * width + x) * n;
      const auto [lo, hi] = candidates(x, min_disparity, n, width);
      // Right pixel x - min - d sits at mirrored column width - 1 - x + min + d.
      const std::uint64_t* rd = r + (width - 1 - x + min_disparity);
      const std::uint64_t lx = l[x];
      const int a = std::min(lo, n), b = std::clamp(hi + 1, a, n);
      std::fill(c, c + a, kMaxCost);
      for (int d = a; d < b; ++d) c[d] = bit_count(lx ^ rd[d]);
      std::fill(c + b, c + n, kMaxCost);
    }
  }
}

// One step along a path: cur[d] = c[d] + min(prev[d], prev[d -+ 1] + p1, prev_min + p2)
// - prev_min, added into sum; returns min_d cur[d]. prev and cur point at d = 0 of
// buffers with a sentinel on either side.
[[gnu::always_inline]] inline std::uint16_t path_step(const std::uint8_t* __restrict c,
                                                      const std::uint16_t* __restrict prev,
                                                      std::uint16_t prev_min, std::uint16_t p1,
                                                      std::uint16_t p2,
                                                      std::uint16_t* __restrict cur,
                                                      std::uint16_t* __restrict sum, int n) {
  const std::uint16_t jump = std::uint16_t(prev_min + p2);
  std::uint16_t m = kSentinel;
  for (int d = 0; d < n; ++d) {
    const std::uint16_t near = std::min<std::uint16_t>(prev[d - 1], prev[d + 1]) + p1;
    const std::uint16_t v =
        std::uint16_t(c[d] + std::min(std::min(prev[d], near), jump) - prev_min);
    cur[d] = v;
    sum[d] = std::uint16_t(sum[d] + v);
    m = std::min(m, v);
  }
  return m;
}

// A path's first pixel: L = C.
[[gnu::always_inline]] inline std::uint16_t path_start(const std::uint8_t* __restrict c,
                                                       std::uint16_t* __restrict cur,
                                                       std::uint16_t* __restrict sum, int n) {
  std::uint16_t m = kSentinel;
  for (int d = 0; d < n; ++d) {
    cur[d] = c[d];
    sum[d] = std::uint16_t(sum[d] + c[d]);
    m = std::min<std::uint16_t>(m, c[d]);
  }
  return m;
}

// Path costs of one direction for a row of pixels: stride n + 2, d = 0 at offset 1.
struct PathRow {
  std::vector<std::uint16_t> cost;
  std::vector<std::uint16_t> min;
  void resize(int width, int n) {
    cost.assign(std::size_t(width) * (n + 2), kSentinel);
    min.assign(width, 0);
  }
  std::uint16_t* at(int x, int n) { return cost.data() + std::size_t(x) * (n + 2) + 1; }
};

struct PassBuffers {
  // along: the path along the row, two pixels (x - s and x, alternating); prev / cur:
  // the paths from the previous row (diagonal behind, straight, diagonal ahead), two rows.
  PathRow along;
  std::array<PathRow, 3> prev, cur;
  std::vector<std::uint16_t> sum;
  void resize(int width, int n) {
    along.resize(2, n);
    for (int i = 0; i < 3; ++i) {
      prev[i].resize(width, n);
      cur[i].resize(width, n);
    }
    sum.assign(n, 0);
  }
};

struct Volume {
  const std::uint8_t* cost;  // [y][x][d]
  const cv::Mat* grey;       // the left image, for the intensity-adaptive P2
  int width, height, n;
};

// Aggregates the paths of one sweep direction: s = +1 sweeps top-left to
// bottom-right (paths from the left, top-left, top, top-right), -1 the opposite.
// out[y][x][d] = sum of those paths (accumulate: += instead of =).
[[gnu::target_clones("avx2", "default")]] void sweep(
    const SgmParams& p, const Volume& v, int s, bool accumulate, PassBuffers& b,
    std::uint16_t* out) {
  const int w = v.width, h = v.height, n = v.n;
  const bool diagonals = p.paths == 8;
  const int y0 = s > 0 ? 0 : h - 1, x0 = s > 0 ? 0 : w - 1;
  std::array<std::uint16_t, 256> p2_by_step;  // P2' for each grey-level step
  for (int step = 0; step < 256; ++step)
    p2_by_step[step] = std::uint16_t(
        p.p2_gradient == 0 ? p.p2
                           : std::max(p.p1 + 1, p.p2 * p.p2_gradient / (p.p2_gradient + step)));
  const auto p2_for = [&](int a, int c) { return p2_by_step[std::abs(a - c)]; };
  const std::uint16_t p1 = std::uint16_t(p.p1);
  for (int y = y0; y >= 0 && y < h; y += s) {
    const std::uint8_t* grey = v.grey->ptr<std::uint8_t>(y);
    const std::uint8_t* grey_prev = y != y0 ? v.grey->ptr<std::uint8_t>(y - s) : nullptr;
    for (int x = x0, a = 0; x >= 0 && x < w; x += s, a ^= 1) {
      const std::uint8_t* c = v.cost + (std::size_t(y) * w + x) * n;
      std::uint16_t* sum = b.sum.data();
      std::fill(sum, sum + n, std::uint16_t(0));
      // Along the row, from x - s.
      b.along.min[a] = x == x0 ? path_start(c, b.along.at(a, n), sum, n)
                               : path_step(c, b.along.at(a ^ 1, n), b.along.min[a ^ 1], p1,
                                           p2_for(grey[x], grey[x - s]), b.along.at(a, n), sum, n);
      // From the previous row: straight (i = 1), diagonal behind (i = 0: x - s) and ahead
      // (i = 2: x + s).
      for (int i = 0; i < 3; ++i) {
        if (!diagonals && i != 1) continue;
        const int xp = x + (i - 1) * s;
        std::uint16_t* cur = b.cur[i].at(x, n);
        b.cur[i].min[x] =
            grey_prev == nullptr || xp < 0 || xp >= w
                ? path_start(c, cur, sum, n)
                : path_step(c, b.prev[i].at(xp, n), b.prev[i].min[xp], p1,
                            p2_for(grey[x], grey_prev[xp]), cur, sum, n);
      }
      std::uint16_t* o = out + (std::size_t(y) * w + x) * n;
      if (accumulate)
        for (int d = 0; d < n; ++d) o[d] = std::uint16_t(o[d] + sum[d]);
      else
        std::copy(sum, sum + n, o);
    }
    std::swap(b.prev, b.cur);
  }
}

// Per-thread buffers of the winner search.
struct WinnerScratch {
  std::vector<std::uint16_t> total, right_cost, right_disp;
  std::vector<std::int16_t> best;
  void resize(int width, int n) {
    total.resize(n);
    right_cost.resize(width);
    right_disp.resize(width);
    best.resize(width);
  }
};

// Winner, uniqueness and sub-pixel fit of the left view; winners of the right view from
// the same sums; then the left-right check, which also says why a pixel failed. s1: the
// second sweep's sums when the sweeps ran apart, else null.
[[gnu::target_clones("avx2", "default")]] void winner_rows(
    const SgmParams& p, const std::uint16_t* s0, const std::uint16_t* s1, int y0, int y1,
    WinnerScratch& scratch, cv::Mat& fixed, cv::Mat& holes) {
  const int n = p.num_disparities, width = fixed.cols;
  std::uint16_t* total = scratch.total.data();
  // Mirrored: right pixel xr at width - 1 - xr, so a left pixel's candidates run upwards.
  std::uint16_t* right_cost = scratch.right_cost.data();
  std::uint16_t* right_disp = scratch.right_disp.data();
  std::int16_t* best = scratch.best.data();
  for (int y = y0; y < y1; ++y) {
    std::int16_t* out = fixed.ptr<std::int16_t>(y);
    std::uint8_t* hole = holes.ptr<std::uint8_t>(y);
    std::fill(right_cost, right_cost + width, std::numeric_limits<std::uint16_t>::max());
    std::fill(right_disp, right_disp + width, std::uint16_t(0));
    for (int x = 0; x < width; ++x) {
      const std::size_t at = (std::size_t(y) * width + x) * n;
      if (s1)
        for (int d = 0; d < n; ++d) total[d] = std::uint16_t(s0[at + d] + s1[at + d]);
      else
        std::copy(s0 + at, s0 + at + n, total);
      std::uint16_t bc = std::numeric_limits<std::uint16_t>::max();
      for (int d = 0; d < n; ++d) bc = std::min(bc, total[d]);
      std::uint16_t bd16 = std::uint16_t(n);
      for (int d = 0; d < n; ++d) bd16 = std::min(bd16, total[d] == bc ? std::uint16_t(d) : std::uint16_t(n));
      const int bd = bd16;
      const auto [lo, hi] = candidates(x, p.min_disparity, n, width);
      std::uint16_t* rc = right_cost + (width - 1 - x + p.min_disparity);
      std::uint16_t* rd = right_disp + (width - 1 - x + p.min_disparity);
      for (int d = lo; d <= hi; ++d) {
        const bool lower = total[d] < rc[d];
        rc[d] = lower ? total[d] : rc[d];
        rd[d] = lower ? std::uint16_t(d) : rd[d];
      }
      best[x] = std::int16_t(bd);
      hole[x] = kValid;
      // No disparity but the best and its neighbours within the ratio (0 = no check).
      const std::uint16_t limit = std::uint16_t(
          std::min<std::uint32_t>(bc + std::uint32_t(bc) * p.uniqueness_ratio / 100, 0xffff));
      std::uint16_t close = 0;
      if (p.uniqueness_ratio > 0)
        for (int d = 0; d < n; ++d)
          close = std::uint16_t(close + ((total[d] <= limit) & (unsigned(d - bd + 1) > 2u)));
      if (close != 0) {
        out[x] = kInvalid;
        hole[x] = kMismatch;
        best[x] = -1;
        continue;
      }
      float shift = 0;
      if (p.subpixel != Subpixel::None && bd > 0 && bd < n - 1) {
        const float cm = total[bd - 1], c = total[bd], cp = total[bd + 1];
        const float denom = p.subpixel == Subpixel::Parabola ? 2 * (cm - 2 * c + cp)
                                                             : 2 * (std::max(cm, cp) - c);
        if (denom > 0) shift = (cm - cp) / denom;
      }
      out[x] = static_cast<std::int16_t>(std::lround((p.min_disparity + bd + shift) * 16));
    }
    if (p.lr_check < 0) continue;
    for (int x = 0; x < width; ++x) {
      if (best[x] < 0) continue;
      const int xr = x - p.min_disparity - best[x];
      const int dr = xr >= 0 && xr < width ? right_disp[width - 1 - xr] : -1;
      if (dr >= 0 && std::abs(dr - best[x]) <= p.lr_check) continue;
      out[x] = kInvalid;
      // The right camera sees something nearer at xr: this pixel is hidden there.
      hole[x] = dr > best[x] ? kOccluded : kMismatch;
    }
  }
}

}  // namespace

struct SemiGlobalMatcher::Impl {
  SgmParams p;
  std::vector<std::uint64_t> census_left, census_right;
  std::vector<std::uint8_t> cost;
  std::array<std::vector<std::uint16_t>, 2> summed;
  std::array<PassBuffers, 2> passes;
  std::array<WinnerScratch, 2> winners;
  std::array<cv::Mat, 2> padded;
  std::array<cv::Mat, 8> nearest;  // fill_holes: per direction
  cv::Mat fixed, holes, filled, median_in, median_out, hole_mask;
  SpeckleFilter speckles;
  BandPool pool;

  explicit Impl(const SgmParams& params) : p(params), pool(std::min(params.threads, 2)) {}

  // Hirschmueller 2008, 4.3: each hole takes the disparities first met along 8
  // directions; occlusions the second lowest (the background), mismatches the median.
  void fill_holes() {
    const int w = fixed.cols, h = fixed.rows;
    constexpr int kDirs = 8;
    static const int dx[kDirs] = {1, -1, 0, 0, 1, -1, 1, -1};
    static const int dy[kDirs] = {0, 0, 1, -1, 1, -1, -1, 1};
    // nearest[k]: the valid disparity first met from each pixel going against direction k.
    for (int k = 0; k < kDirs; ++k) {
      nearest[k].create(h, w, CV_16SC1);
      const int sy = dy[k] > 0 ? 1 : -1, sx = dx[k] > 0 ? 1 : -1;
      for (int y = sy > 0 ? 0 : h - 1; y >= 0 && y < h; y += sy)
        for (int x = sx > 0 ? 0 : w - 1; x >= 0 && x < w; x += sx) {
          const std::int16_t d = fixed.at<std::int16_t>(y, x);
          const int px = x - dx[k], py = y - dy[k];
          nearest[k].at<std::int16_t>(y, x) =
              d != kInvalid                                 ? d
              : px < 0 || px >= w || py < 0 || py >= h      ? kInvalid
                                                            : nearest[k].at<std::int16_t>(py, px);
        }
    }
    fixed.copyTo(filled);
    std::array<std::int16_t, kDirs> found;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (fixed.at<std::int16_t>(y, x) != kInvalid) continue;
        int m = 0;  // found[0..m) sorted
        for (int k = 0; k < kDirs; ++k) {
          const std::int16_t d = nearest[k].at<std::int16_t>(y, x);
          if (d == kInvalid) continue;
          int i = m++;
          for (; i > 0 && found[i - 1] > d; --i) found[i] = found[i - 1];
          found[i] = d;
        }
        if (m == 0) continue;
        filled.at<std::int16_t>(y, x) =
            holes.at<std::uint8_t>(y, x) == kOccluded ? found[std::min(1, m - 1)] : found[m / 2];
      }
    std::swap(fixed, filled);
  }

  // 3x3 median (cv::medianBlur on 16 bits, holes as 0); holes stay holes.
  void median3() {
    const std::int16_t offset = std::int16_t(16 - 16 * p.min_disparity);
    cv::compare(fixed, kInvalid, hole_mask, cv::CMP_EQ);
    fixed.convertTo(median_in, CV_16U, 1, offset);
    median_in.setTo(0, hole_mask);
    cv::medianBlur(median_in, median_out, 3);
    median_out.convertTo(filled, CV_16S, 1, -offset);
    filled.setTo(kInvalid, hole_mask);
    std::swap(fixed, filled);
  }

  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
    check_grey_pair("semi-global matcher", left, right);
    const int w = left.cols, h = left.rows, n = p.num_disparities;
    const int threads = pool.size();
    const std::size_t cells = std::size_t(w) * h * n;
    cost.resize(cells);
    for (int i = 0; i < threads; ++i) summed[i].resize(cells);
    const auto rows = [&](int i) { return std::pair(h * i / threads, h * (i + 1) / threads); };

    pool.run([&](int i) {
      if (i == 0) census(left, false, padded[0], census_left);
      if (i == 1 || threads == 1) census(right, true, padded[1], census_right);
    });
    pool.run([&](int i) {
      const auto [y0, y1] = rows(i);
      cost_rows(census_left.data(), census_right.data(), w, n, p.min_disparity, y0, y1,
                cost.data());
    });
    const Volume v{cost.data(), &left, w, h, n};
    pool.run([&](int i) {
      passes[i].resize(w, n);
      sweep(p, v, +1, false, passes[i], summed[i].data());
      if (threads == 1) sweep(p, v, -1, true, passes[i], summed[0].data());
      else sweep(p, v, -1, false, passes[i], summed[1].data());
    });
    fixed.create(h, w, CV_16SC1);
    holes.create(h, w, CV_8UC1);
    pool.run([&](int i) {
      const auto [y0, y1] = rows(i);
      winners[i].resize(w, n);
      winner_rows(p, summed[0].data(), threads > 1 ? summed[1].data() : nullptr, y0, y1,
                  winners[i], fixed, holes);
    });

    if (p.speckle_window > 0) {
      speckles.apply(fixed, kInvalid, p.speckle_window, p.speckle_range * 16);
      // Pixels the speckle filter removed (invalid but not yet classed) are mismatches.
      for (int y = 0; y < h; ++y) {
        const std::int16_t* f = fixed.ptr<std::int16_t>(y);
        std::uint8_t* hole = holes.ptr<std::uint8_t>(y);
        for (int x = 0; x < w; ++x)
          hole[x] = f[x] == kInvalid && hole[x] == kValid ? std::uint8_t(kMismatch) : hole[x];
      }
    }
    if (p.fill == HoleFill::Hirschmueller) fill_holes();
    if (p.median) median3();

    disparity.create(h, w, CV_32FC1);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int y = 0; y < h; ++y) {
      const std::int16_t* s = fixed.ptr<std::int16_t>(y);
      float* o = disparity.ptr<float>(y);
      for (int x = 0; x < w; ++x) o[x] = s[x] == kInvalid ? nan : s[x] * (1.0f / 16);
    }
  }
};

SemiGlobalMatcher::SemiGlobalMatcher(const SgmParams& params) {
  if (std::string problem = check(params); !problem.empty()) throw Error(problem);
  impl_ = std::make_unique<Impl>(params);
}

SemiGlobalMatcher::~SemiGlobalMatcher() = default;

void SemiGlobalMatcher::compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity) {
  impl_->compute(left, right, disparity);
}

const SgmParams& SemiGlobalMatcher::params() const { return impl_->p; }

}  // namespace mxr::stereo
