// The block matcher's row loop, written once over an `Ops` policy that does the work on a
// run of disparities (a plain loop, or SIMD). Included by block_match.cpp (baseline
// instruction set), block_match_avx2.cpp and block_match_avx512.cpp; everything here has
// internal linkage so the two compilations never merge.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "nodes/stereo/block_match.hpp"

namespace mxr::stereo::kernel {

inline constexpr std::int16_t kInvalid = std::numeric_limits<std::int16_t>::min();
// Window sums are made for a run of pixels before any is judged, so the judging (a chain
// of dependent reductions per pixel) of one pixel overlaps the next in the CPU.
inline constexpr int kRun = 16;

// What one band of rows needs: the prefiltered images, the texture map and the output.
struct Frame {
  const cv::Mat* left;     // CV_8UC1 prefiltered left
  const cv::Mat* right;    // CV_8UC1 prefiltered right, mirrored, padded by `pad` each side
  const cv::Mat* texture;  // CV_32SC1 window sums of texture, or empty
  cv::Mat* out;            // CV_16SC1 disparity * 16, kInvalid where none
  int pad;
  int x_min, x_max;  // the columns with a full window and search range
  const std::uint8_t* zero_left;
  const std::uint8_t* zero_right;
};

// Per-thread running sums. T is the cost type (uint16_t or uint32_t).
template <class T>
struct Band {
  std::vector<T> col;                    // [x][d]: SAD of column x over the window's rows
  std::vector<T> sad;                    // [d]: SAD of the current window
  std::vector<T> cost;                   // [x]: the winner's SAD, for the left-right check
  std::vector<T> right_cost;             // [right x]: the lowest winner's SAD that chose it
  std::vector<std::int16_t> right_disp;  // and that winner's disparity * 16

  void resize(int width, int ndisp) {
    col.assign(static_cast<std::size_t>(width) * ndisp, 0);
    sad.assign(std::size_t(kRun + 1) * ndisp, 0);
    cost.assign(width, 0);
    right_cost.assign(width, 0);
    right_disp.assign(width, 0);
  }
};

// block_match_avx512.cpp: 16-bit costs, num_disparities a multiple of 32.
void match_rows_avx512(const BlockMatchParams& p, const Frame& f, Band<std::uint16_t>& b, int y0,
                       int y1);
// block_match_avx2.cpp: the row loop compiled for AVX2.
void match_rows_avx2(const BlockMatchParams& p, const Frame& f, Band<std::uint16_t>& b, int y0,
                     int y1);
void match_rows_avx2(const BlockMatchParams& p, const Frame& f, Band<std::uint32_t>& b, int y0,
                     int y1);

namespace {

inline std::uint8_t absdiff(std::uint8_t a, std::uint8_t b) {
  return static_cast<std::uint8_t>(std::max(a, b) - std::min(a, b));
}

// Plain loops over d; the compiler vectorises them for whatever target it compiles for.
template <class T>
struct LoopOps {
  // Columns xc = x0 .. x0 + count - 1 of a row: column sum xc gains |la[xc] - ra[d - xc]|
  // and loses |ls[xc] - rs[d - xc]|; window sum i + 1 is window sum i plus column xc, minus
  // column xc - w where xc >= old_from. Slot 0 of `sad` holds the window before the run.
  static void update(const std::uint8_t* __restrict la, const std::uint8_t* __restrict ls,
                     const std::uint8_t* __restrict ra, const std::uint8_t* __restrict rs,
                     T* __restrict col, int x0, int count, int old_from, int w, T* __restrict sad,
                     int n) {
    for (int i = 0; i < count; ++i) {
      const int xc = x0 + i;
      T* cx = col + std::size_t(xc) * n;
      const T* old = xc >= old_from ? cx - std::size_t(w) * n : nullptr;
      const T* prev = sad + std::size_t(i) * n;
      T* next = sad + std::size_t(i + 1) * n;
      for (int d = 0; d < n; ++d) {
        const T c = T(cx[d] + absdiff(la[xc], ra[d - xc]) - absdiff(ls[xc], rs[d - xc]));
        cx[d] = c;
        next[d] = T(prev[d] + c - (old ? old[d] : T(0)));
      }
    }
  }
  // The lowest cost and the lowest disparity that has it.
  static int winner(const T* __restrict sad, int n, T& best_cost) {
    T m = std::numeric_limits<T>::max();
    for (int d = 0; d < n; ++d) m = std::min(m, sad[d]);
    T best = T(n);
    for (int d = 0; d < n; ++d) best = std::min(best, sad[d] == m ? T(d) : T(n));
    best_cost = m;
    return best;
  }
  // No disparity but the best and its neighbours costs at most t.
  static bool unique(const T* __restrict sad, int n, T t, int best) {
    T close = 0;
    for (int d = 0; d < n; ++d)
      close = T(close + ((sad[d] <= t) & (unsigned(d - best + 1) > 2u) ? 1 : 0));
    return close == 0;
  }
};

// Winner, uniqueness, texture and sub-pixel fit for the pixels x0 .. x0 + count - 1, whose window costs lie at sad, sad + ndisp, ... First the searches
// over disparities, one pixel at a time; then the decisions, which are the same for every
// pixel and have no branches, in loops across the run that the compiler vectorises.
template <class T, class Ops>
[[gnu::always_inline]] inline void judge(const BlockMatchParams& p, Band<T>& b, const T* sad,
                                         int x0, int count, const std::int32_t* tex,
                                         int tex_threshold, std::int16_t* out) {
  const int ndisp = p.num_disparities;
  std::int32_t best[kRun], ok[kRun];
  float cm[kRun], c[kRun], cp[kRun];
  for (int i = 0; i < count; ++i, sad += ndisp) {
    const int x = x0 + i;
    T best_cost;
    const int bd = Ops::winner(sad, ndisp, best_cost);
    b.cost[x] = best_cost;
    bool unique = true;
    if (p.uniqueness_ratio > 0) {
      // No disparity other than the best and its neighbours within the ratio.
      // uniqueness_ratio <= 100 and costs below 2^25 keep this within 32 bits.
      const std::uint32_t thresh = best_cost + std::uint32_t(best_cost) * p.uniqueness_ratio / 100;
      unique = Ops::unique(sad, ndisp, static_cast<T>(std::min<std::uint32_t>(
                                           thresh, std::numeric_limits<T>::max())), bd);
    }
    best[i] = bd;
    ok[i] = unique && (tex == nullptr || tex[x] >= tex_threshold);
    // At the ends of the range both neighbours are the best itself: no fit.
    const bool inner = bd > 0 && bd < ndisp - 1;
    cm[i] = sad[inner ? bd - 1 : bd];
    c[i] = best_cost;
    cp[i] = sad[inner ? bd + 1 : bd];
  }
  const int base16 = p.min_disparity * 16;
  if (p.subpixel == Subpixel::None) {
    for (int i = 0; i < count; ++i)
      out[x0 + i] = ok[i] ? static_cast<std::int16_t>(base16 + best[i] * 16) : kInvalid;
    return;
  }
  const bool parabola = p.subpixel == Subpixel::Parabola;
  for (int i = 0; i < count; ++i) {
    const float denom =
        parabola ? 2 * (cm[i] - 2 * c[i] + cp[i]) : 2 * (std::max(cm[i], cp[i]) - c[i]);
    const float shift = 16 * (cm[i] - cp[i]) / (denom > 0 ? denom : 1.0f);  // 1/16 px, within +-8
    const int fit = denom > 0 ? static_cast<int>(shift + (shift < 0 ? -0.5f : 0.5f)) : 0;
    out[x0 + i] = ok[i] ? static_cast<std::int16_t>(base16 + best[i] * 16 + fit) : kInvalid;
  }
}

// The left-right check of one row, as cv::StereoBM does it (validateDisparity): each right
// pixel takes the disparity of the cheapest surviving left winner that lands on it; a left
// pixel fails when the right pixels at both roundings of its disparity took disparities
// more than lr_check px from its own. A right pixel nobody chose says nothing, so occluded
// and textureless areas keep what the other filters left.
template <class T>
void left_right_check(const BlockMatchParams& p, const Frame& f, Band<T>& b, std::int16_t* out) {
  const int limit = 16 * p.lr_check;
  std::fill(b.right_cost.begin(), b.right_cost.end(), std::numeric_limits<T>::max());
  std::fill(b.right_disp.begin(), b.right_disp.end(), kInvalid);
  for (int x = f.x_min; x <= f.x_max; ++x) {
    const int d = out[x];
    if (d == kInvalid) continue;
    const int xr = x - ((d + 8) >> 4);
    if (b.cost[x] < b.right_cost[xr]) {
      b.right_cost[xr] = b.cost[x];
      b.right_disp[xr] = static_cast<std::int16_t>(d);
    }
  }
  const int width = static_cast<int>(b.right_disp.size());
  const auto disagrees = [&](int xr, int d) {
    return xr >= 0 && xr < width && b.right_disp[xr] != kInvalid &&
           std::abs(b.right_disp[xr] - d) > limit;
  };
  for (int x = f.x_min; x <= f.x_max; ++x) {
    const int d = out[x];
    if (d != kInvalid && disagrees(x - (d >> 4), d) && disagrees(x - ((d + 15) >> 4), d))
      out[x] = kInvalid;
  }
}

// Rows [y0, y1) of the output.
template <class T, class Ops>
void match_rows(const BlockMatchParams& p, const Frame& f, Band<T>& b, int y0, int y1) {
  const int height = f.left->rows;
  const int ndisp = p.num_disparities, r = p.block_size / 2, w = p.block_size;
  y0 = std::max(y0, r);
  y1 = std::min(y1, height - r);
  if (y0 >= y1 || f.x_min > f.x_max) return;
  // Right pixel x - min_disparity - d sits at mirrored column base0 - x + d.
  const int base0 = f.left->cols - 1 + p.min_disparity + f.pad;
  const int c0 = f.x_min - r, c1 = f.x_max + r;  // the columns the windows use
  T* col = b.col.data();
  T* sad = b.sad.data();
  const int tex_threshold = f.texture->empty() ? 0 : p.texture_threshold;

  // Column sums over rows y0 - r .. y0 + r - 1; each output row then adds row y + r and
  // removes row y - r - 1 (a zero row for the band's first output row).
  std::fill(b.col.begin(), b.col.end(), T(0));
  for (int y = y0 - r; y < y0 + r; ++y) {
    const std::uint8_t* lrow = f.left->ptr<std::uint8_t>(y);
    const std::uint8_t* rrow = f.right->ptr<std::uint8_t>(y);
    for (int run = c0; run <= c1; run += kRun)
      Ops::update(lrow, f.zero_left, rrow + base0, f.zero_right + base0, col, run,
                  std::min(kRun, c1 + 1 - run), std::numeric_limits<int>::max(), w, sad, ndisp);
  }

  for (int y = y0; y < y1; ++y) {
    const std::uint8_t* ladd = f.left->ptr<std::uint8_t>(y + r);
    const std::uint8_t* radd = f.right->ptr<std::uint8_t>(y + r);
    const std::uint8_t* lsub = y > y0 ? f.left->ptr<std::uint8_t>(y - r - 1) : f.zero_left;
    const std::uint8_t* rsub = y > y0 ? f.right->ptr<std::uint8_t>(y - r - 1) : f.zero_right;
    const std::int32_t* tex = tex_threshold > 0 ? f.texture->ptr<std::int32_t>(y) : nullptr;
    std::int16_t* out = f.out->ptr<std::int16_t>(y);
    std::fill(sad, sad + ndisp, T(0));
  
    for (int run = c0; run <= c1; run += kRun) {
      const int end = std::min(run + kRun, c1 + 1);
      // Column xc enters the window of pixel xc - r; column xc - w leaves it.
      Ops::update(ladd, lsub, radd + base0, rsub + base0, col, run, end - run, c0 + w, w, sad,
                  ndisp);
      const int first = std::max(run, f.x_min + r);
      if (first < end)
        judge<T, Ops>(p, b, sad + std::size_t(first - run + 1) * ndisp, first - r, end - first,
                      tex, tex_threshold, out);
      std::copy(sad + std::size_t(end - run) * ndisp, sad + std::size_t(end - run + 1) * ndisp, sad);
    }

    if (p.lr_check >= 0) left_right_check(p, f, b, out);
  }
}

}  // namespace
}  // namespace mxr::stereo::kernel
