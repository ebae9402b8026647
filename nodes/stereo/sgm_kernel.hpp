// The semi-global matcher's sweeps, written once over an `Ops` policy that does the work on
// a chunk of disparities held in one vector register of 16-bit lanes (SSE2-width plain
// loops, AVX2, AVX-512). Included by sgm.cpp (baseline), sgm_avx2.cpp and sgm_avx512.cpp;
// everything here but the declarations of the per-ISA entry points has internal linkage,
// so the compilations never merge.
//
// What one sweep computes, per pixel p in sweep order and for each of its paths r (along
// the row, and from the previous row: diagonal behind, straight, diagonal ahead):
//
//   L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d-+1) + P1, m + P2') - m,
//   m = min_k L_r(p-r, k),   C(p, d) = popcount(census_L(p) ^ census_R(p - d))
//
// and the sum of its paths, which it either stores (the first half of the rows it meets)
// or adds to the other sweep's stored sum and hands to the winner search (the second
// half). The cost is computed where it is used, so no cost volume exists; a path's start
// reads an all-zero predecessor, which makes L = C without a branch.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <utility>
#include <opencv2/core.hpp>
#include <vector>

#include "nodes/stereo/sgm.hpp"

namespace mxr::stereo::sgm {

inline constexpr std::uint16_t kMaxCost = 63;  // bits of a 9x7 census
// Path costs stay below kMaxCost + P2 <= 1063 and sums of 8 paths below 2^14, so 16-bit
// lanes hold them and a sentinel above them all.
inline constexpr std::uint16_t kSentinel = 0x3fff;
inline constexpr int kMaxLanes = 32;

// Grow-only, 64-byte aligned storage for vectors of 16-bit lanes.
class Buffer {
 public:
  std::uint16_t* get(std::size_t count) {
    if (count > size_) {
      data_.reset(static_cast<std::uint16_t*>(
          std::aligned_alloc(64, (count * sizeof(std::uint16_t) + 63) / 64 * 64)));
      if (!data_) throw std::bad_alloc();
      size_ = count;
    }
    return data_.get();
  }

 private:
  struct Free {
    void operator()(std::uint16_t* p) const { std::free(p); }
  };
  std::unique_ptr<std::uint16_t[], Free> data_;
  std::size_t size_ = 0;
};

// What both sweeps read and write.
struct Frame {
  // Census transforms as four 16-bit planes (bits 16j .. 16j + 15 in plane j). Left:
  // pixel (x, y) at y * width + x. Right: rows mirrored and padded, so that right pixel
  // xr sits at y * right_stride + pad + width - 1 - xr and the candidates x - min - d of a
  // left pixel lie at increasing addresses for d = 0 .. n - 1.
  const std::uint16_t* left[4];
  const std::uint16_t* right[4];
  int right_stride, pad;
  const cv::Mat* grey;  // the left image, for P2' from the grey-level step
  int width, height, n, min_disparity;
  std::uint16_t p1;
  const std::uint16_t* p2_by_step;  // P2' for each grey-level step 0 .. 255
  std::uint16_t* sums;              // [y][x][d]: the first sweep to reach a row stores here
};

// A sweep direction's state between the calls that run its rows. The layouts below are
// the 16-bit sweep's; the byte sweep keeps its own in the same buffers (bytes::ByteRows).
struct Pass {
  Buffer along;  // the path along the row: two pixels of n lanes
  // The three paths from the previous row, for two rows (previous, current): each row
  // (width + 2) pixels, the values of pixels -1 and width zero (paths that start at the
  // border); a pixel is `stride` lanes with its n values at offset kLanes, the lanes
  // before hold kSentinel, read as d = -1 and, from the pixel before, as d = n (after the
  // last row, kLanes more sentinels).
  Buffer rows;
  std::vector<std::uint16_t> mins;  // [row][path][x + 1]
  Buffer total;                     // one row's full sums, width * n
  Buffer zero;                      // a zero pixel: the predecessor on a sweep's first row
                                    // (the byte sweep: each pixel's P2')
  int current = 0;                  // which of the two rows is the current one
  bool started = false;             // a row of this frame has been swept; reset per frame
  // The layout its sentinels were written for: width, lanes per pixel, bytes per lane.
  int laid_out_width = -1, laid_out_stride = -1, laid_out_lane = -1;
};

// Receives each row's full sums (total: [x][d]) in the second half.
using RowSink = void (*)(void* context, int y, const std::uint16_t* total);

// Sweep direction s = +1 runs top to bottom and left to right (paths from the left, top
// left, top, top right), s = -1 the opposite. Rows y (in sweep order) from `from` up to,
// not including, `to`; combine: add the stored sums and call sink, else store them.
struct Rows {
  int s, from, to;
  bool combine;
};

void sweep_baseline(const Frame& f, bool diagonals, const Rows& rows, Pass& pass, RowSink sink,
                    void* context);
void sweep_avx2(const Frame& f, bool diagonals, const Rows& rows, Pass& pass, RowSink sink,
                void* context);
// n a multiple of 32; the CPU has AVX-512 BW and BITALG.
void sweep_avx512(const Frame& f, bool diagonals, const Rows& rows, Pass& pass, RowSink sink,
                  void* context);
// The same in 8-bit lanes (bytes::sweep below), 64 disparities a register: path costs stay
// below kMaxCost + P2, so this needs P2 <= kMaxBytesP2, and n a multiple of 64.
inline constexpr int kMaxBytesP2 = 255 - kMaxCost;
void sweep_avx512_bytes(const Frame& f, bool diagonals, const Rows& rows, Pass& pass,
                        RowSink sink, void* context);
// The same in AVX2, 32 disparities a register: n a multiple of 32, P2 <= kMaxBytesP2.
void sweep_avx2_bytes(const Frame& f, bool diagonals, const Rows& rows, Pass& pass,
                      RowSink sink, void* context);

// One row of the sub-pixel fit: out[x] = 16 (min_disparity + best[x] + shift), rounded half
// away from zero, shift from the sums total[x][best[x] -+ 1] by `mode` (none where best[x]
// is the first or last candidate, or the fit is not a minimum); `none` where best[x] < 0.
struct FitRow {
  const std::uint16_t* total;  // [x][d]
  const std::int16_t* best;
  int width, n, min_disparity;
  Subpixel mode;
  std::int16_t none;
  std::int16_t* out;
};

void fit_baseline(const FitRow& r);
void fit_avx512(const FitRow& r);

// Row y of the 9x7 census planes (sgm.cpp's census() says which bit is which) into
// planes[j][0 .. w), from `padded`, the image with a 4 x 3 replicated border.
void census_row_avx512(const cv::Mat& padded, int y, int w, std::uint16_t* const planes[4]);

// One row of the winner search. For each left pixel x: best[x] = the disparity of the
// lowest sum (the first on ties), or -1 where a disparity not next to it sums within
// uniqueness_ratio % of it (0: no check). For each right pixel xr: right_cost and
// right_disp at pad + width - 1 - xr (mirrored, so a left pixel's candidates run upwards;
// pad lanes on either side take the candidates outside the image) keep the lowest sum of
// the left pixels landing on it and its disparity (the first on ties); the caller fills
// them with 0xffff and 0 per row.
struct WinnerRow {
  const std::uint16_t* total;  // [x][d]
  int width, n, min_disparity, pad, uniqueness_ratio;
  std::uint16_t* right_cost;
  std::uint16_t* right_disp;
  std::int16_t* best;
};

void winners_baseline(const WinnerRow& r);
void winners_avx2(const WinnerRow& r);
void winners_avx512(const WinnerRow& r);  // n a multiple of 32

namespace {

// The Ops of N 16-bit lanes in GCC's vector extensions: the compiler picks the
// instructions of whatever target it builds for (the baseline x86-64: SSE2).
typedef std::uint16_t U16x8 __attribute__((vector_size(16)));
typedef std::uint16_t U16x16 __attribute__((vector_size(32)));
typedef std::uint16_t U16x32 __attribute__((vector_size(64)));

template <class Vector>
struct VectorOps {
  using V = Vector;
  static constexpr int N = sizeof(V) / sizeof(std::uint16_t);
  static constexpr int kLanes = N;

  // Lane i holds (i + shift) % N.
  template <std::size_t... I>
  static constexpr V rotation(int shift, std::index_sequence<I...>) {
    return V{std::uint16_t((int(I) + shift) % N)...};
  }
  template <int kShift>
  static constexpr V kRotation = rotation(kShift, std::make_index_sequence<N>{});
  static V lanes(int first) { return kRotation<0> + std::uint16_t(first); }

  static V set1(std::uint16_t a) { return V{} + a; }
  static V load(const std::uint16_t* p) {
    V v;
    std::memcpy(&v, p, sizeof v);
    return v;
  }
  static V loadu(const std::uint16_t* p) { return load(p); }
  static void store(std::uint16_t* p, V a) { std::memcpy(p, &a, sizeof a); }
  static V add(V a, V b) { return a + b; }
  static V sub(V a, V b) { return a - b; }
  static V min(V a, V b) { return a < b ? a : b; }
  // Lanes kFirst .. kFirst + N - 1 of the 2N lanes [a, b]. clang (the fuzz build) has no
  // __builtin_shuffle; its __builtin_shufflevector takes the lanes as constants.
  template <int kFirst>
  static V window(V a, V b) {
#if defined(__clang__)
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return __builtin_shufflevector(a, b, (kFirst + int(I))...);
    }(std::make_index_sequence<N>{});
#else
    return __builtin_shuffle(a, b, kRotation<0> + std::uint16_t(kFirst));
#endif
  }
  // [before[N - 1], here[0 .. N - 2]] and [here[1 .. N - 1], after[0]].
  static V shift_down(V before, V here) { return window<N - 1>(before, here); }
  static V shift_up(V here, V after) { return window<1>(here, after); }
  // By halves: log2(N) rotations.
  template <int kShift = N / 2>
  static std::uint16_t hmin(V a) {
    a = min(a, window<kShift>(a, a));
    if constexpr (kShift == 1) return a[0];
    else return hmin<kShift / 2>(a);
  }
  // Whether any lane of a comparison's result is set.
  template <class Mask>
  static bool any(Mask m) {
    std::uint64_t words[sizeof m / 8], all = 0;
    std::memcpy(words, &m, sizeof m);
    for (std::uint64_t w : words) all |= w;
    return all != 0;
  }
  // Bits per lane by halves (SWAR): the baseline x86-64 has no popcount.
  static V bits(V v) {
    v = v - ((v >> 1) & 0x5555);
    v = (v & 0x3333) + ((v >> 2) & 0x3333);
    v = (v + (v >> 4)) & 0x0f0f;
    return (v + (v >> 8)) & 0x1f;
  }
  static V cost(V l0, V l1, V l2, V l3, const std::uint16_t* r0, const std::uint16_t* r1,
                const std::uint16_t* r2, const std::uint16_t* r3) {
    return bits(l0 ^ load(r0)) + bits(l1 ^ load(r1)) + bits(l2 ^ load(r2)) + bits(l3 ^ load(r3));
  }
  // Lanes d .. d + N - 1 outside lo .. hi take `value`.
  static V outside(V c, V value, int d, int lo, int hi) {
    const V index = lanes(d);
    return index < std::uint16_t(lo) || index > std::uint16_t(hi) ? value : c;
  }
};

template <class V>
void winners(const WinnerRow& r) {
  using Ops = VectorOps<V>;
  using Mask = decltype(V{} < V{});
  constexpr int L = Ops::kLanes;
  const int n = r.n;
  const V none = Ops::set1(std::uint16_t(n));
  for (int x = 0; x < r.width; ++x) {
    const std::uint16_t* t = r.total + std::size_t(x) * n;
    V m = Ops::load(t);
    for (int d = L; d < n; d += L) m = Ops::min(m, Ops::load(t + d));
    const std::uint16_t bc = Ops::hmin(m);
    const V lowest = Ops::set1(bc);
    V first = none;
    std::uint16_t* rc = r.right_cost + (r.pad + r.width - 1 - x + r.min_disparity);
    std::uint16_t* rd = r.right_disp + (r.pad + r.width - 1 - x + r.min_disparity);
    for (int d = 0; d < n; d += L) {
      const V v = Ops::load(t + d), c = Ops::load(rc + d), index = Ops::lanes(d);
      first = Ops::min(first, v == lowest ? index : none);
      const Mask lower = v < c;
      Ops::store(rc + d, lower ? v : c);
      Ops::store(rd + d, lower ? index : Ops::load(rd + d));
    }
    const std::uint16_t bd = Ops::hmin(first);
    r.best[x] = std::int16_t(bd);
    if (r.uniqueness_ratio == 0) continue;
    const V limit = Ops::set1(std::uint16_t(
        std::min<std::uint32_t>(bc + std::uint32_t(bc) * r.uniqueness_ratio / 100, 0xffff)));
    // d - (bd - 1) > 2 in 16 bits: d is neither bd nor next to it.
    const V before = Ops::set1(std::uint16_t(bd - 1));
    Mask close{};
    for (int d = 0; d < n; d += L)
      close |= (Ops::load(t + d) <= limit) & (Ops::lanes(d) - before > 2);
    if (Ops::any(close)) r.best[x] = -1;
  }
}

// One row of one sweep. Ops::V holds Ops::kLanes disparities.
template <class Ops, bool kDiagonals, bool kCombine>
void sweep_row(const Frame& f, int s, int y, bool first_row, Pass& pass, RowSink sink,
               void* context) {
  using V = typename Ops::V;
  constexpr int L = Ops::kLanes;
  const int w = f.width, n = f.n, chunks = n / L, stride = n + L;
  const std::size_t row_size = std::size_t(w + 2) * stride;
  std::uint16_t* rows = pass.rows.get(2 * 3 * row_size + L);
  const int cur = pass.current, prev = cur ^ 1;
  // Path i (0: diagonal behind, 1: straight, 2: diagonal ahead) of row `which`, pixel x.
  const auto path = [&](int which, int i, int x) {
    return rows + (std::size_t(which) * 3 + i) * row_size + std::size_t(x + 1) * stride + L;
  };
  const auto min_of = [&](int which, int i, int x) -> std::uint16_t& {
    return pass.mins[(std::size_t(which) * 3 + i) * (w + 2) + (x + 1)];
  };
  std::uint16_t* along = pass.along.get(2 * std::size_t(n));
  std::uint16_t* total = pass.total.get(std::size_t(w) * n);
  const std::uint16_t* zero = pass.zero.get(stride + 1) + L;

  const std::uint8_t* grey = f.grey->ptr<std::uint8_t>(y);
  const std::uint8_t* grey_prev = first_row ? grey : f.grey->ptr<std::uint8_t>(y - s);
  const std::size_t left_row = std::size_t(y) * w;
  const std::size_t right_row = std::size_t(y) * f.right_stride + f.pad + w - 1 + f.min_disparity;
  const V sentinel = Ops::set1(kSentinel), p1 = Ops::set1(f.p1), max_cost = Ops::set1(kMaxCost);

  const int x0 = s > 0 ? 0 : w - 1;
  std::fill(along, along + n, std::uint16_t(0));  // the row's first pixel starts the path
  std::uint16_t along_min = 0;
  for (int x = x0, a = 1; x >= 0 && x < w; x += s, a ^= 1) {
    const V l0 = Ops::set1(f.left[0][left_row + x]), l1 = Ops::set1(f.left[1][left_row + x]),
            l2 = Ops::set1(f.left[2][left_row + x]), l3 = Ops::set1(f.left[3][left_row + x]);
    const std::size_t r0 = right_row - x;
    // Candidates with the right pixel x - min - d outside the image cost the maximum.
    const int lo = std::max(0, x - f.min_disparity - w + 1), hi = std::min(n - 1, x - f.min_disparity);
    const bool clipped = lo > 0 || hi < n - 1;

    const std::uint16_t* along_prev = along + (a ^ 1) * n;
    std::uint16_t* along_cur = along + a * n;
    const int step_along = x == x0 ? 0 : std::abs(int(grey[x]) - int(grey[x - s]));
    const V along_m = Ops::set1(along_min);
    const V along_jump = Ops::set1(std::uint16_t(along_min + f.p2_by_step[step_along]));

    // Predecessors on the previous row: x - s, x, x + s (the zero pixel on a first row,
    // or past the border, where pixels -1 and width are zero).
    const std::uint16_t* pp[3] = {zero, zero, zero};
    std::uint16_t* pc[3] = {nullptr, nullptr, nullptr};
    V pm[3], jump[3];
    for (int i = 0; i < 3; ++i) {
      if (!kDiagonals && i != 1) continue;
      const int xp = x + (i - 1) * s;
      pp[i] = first_row ? zero : path(prev, i, xp);
      pc[i] = path(cur, i, x);
      const std::uint16_t m = first_row ? 0 : min_of(prev, i, xp);
      const int step = first_row || xp < 0 || xp >= w ? 0 : std::abs(int(grey[x]) - int(grey_prev[xp]));
      pm[i] = Ops::set1(m);
      jump[i] = Ops::set1(std::uint16_t(m + f.p2_by_step[step]));
    }

    V acc_along = sentinel, acc[3] = {sentinel, sentinel, sentinel};
    V before = sentinel, here = Ops::load(along_prev);  // along path: chunks k - 1 and k
    std::uint16_t* const out = kCombine ? total + std::size_t(x) * n
                                        : f.sums + (std::size_t(y) * w + x) * n;
    for (int k = 0; k < chunks; ++k) {
      const int d = k * L;
      V c = Ops::cost(l0, l1, l2, l3, f.right[0] + r0 + d, f.right[1] + r0 + d,
                      f.right[2] + r0 + d, f.right[3] + r0 + d);
      if (clipped) c = Ops::outside(c, max_cost, d, lo, hi);

      // Along the row: the predecessor's chunks k - 1, k, k + 1 from registers.
      const V after = k + 1 < chunks ? Ops::load(along_prev + d + L) : sentinel;
      const V near = Ops::min(Ops::shift_down(before, here), Ops::shift_up(here, after));
      V v = Ops::add(c, Ops::sub(Ops::min(Ops::min(here, Ops::add(near, p1)), along_jump), along_m));
      Ops::store(along_cur + d, v);
      acc_along = Ops::min(acc_along, v);
      V sum = v;
      before = here;
      here = after;

      for (int i = 0; i < 3; ++i) {
        if (!kDiagonals && i != 1) continue;
        const std::uint16_t* q = pp[i] + d;
        const V nb = Ops::min(Ops::loadu(q - 1), Ops::loadu(q + 1));
        const V u = Ops::add(c, Ops::sub(Ops::min(Ops::min(Ops::load(q), Ops::add(nb, p1)), jump[i]), pm[i]));
        Ops::store(pc[i] + d, u);
        acc[i] = Ops::min(acc[i], u);
        sum = Ops::add(sum, u);
      }
      if constexpr (kCombine)
        Ops::store(out + d, Ops::add(sum, Ops::load(f.sums + (std::size_t(y) * w + x) * n + d)));
      else
        Ops::store(out + d, sum);
    }
    along_min = Ops::hmin(acc_along);
    for (int i = 0; i < 3; ++i)
      if (kDiagonals || i == 1) min_of(cur, i, x) = Ops::hmin(acc[i]);
  }
  pass.current = prev;
  if constexpr (kCombine) sink(context, y, total);
}

template <class Ops>
void sweep(const Frame& f, bool diagonals, const Rows& r, Pass& pass, RowSink sink, void* context) {
  constexpr int L = Ops::kLanes;
  const int w = f.width, n = f.n, stride = n + L;
  if (pass.laid_out_width != w || pass.laid_out_stride != stride || pass.laid_out_lane != 2) {
    // Sentinel lanes, zero border pixels, a zero predecessor: the sweeps never write them.
    const std::size_t row_size = std::size_t(w + 2) * stride;
    std::uint16_t* rows = pass.rows.get(2 * 3 * row_size + L);
    for (std::size_t row = 0; row < 6; ++row)
      for (int x = -1; x <= w; ++x) {
        std::uint16_t* px = rows + row * row_size + std::size_t(x + 1) * stride;
        std::fill(px, px + L, kSentinel);
        std::fill(px + L, px + stride, std::uint16_t(0));
      }
    std::fill(rows + 6 * row_size, rows + 6 * row_size + L, kSentinel);
    pass.mins.assign(std::size_t(6) * (w + 2), 0);
    std::uint16_t* zero = pass.zero.get(stride + 1);
    std::fill(zero, zero + stride + 1, std::uint16_t(0));
    pass.laid_out_width = w;
    pass.laid_out_stride = stride;
    pass.laid_out_lane = 2;
  }
  for (int y = r.from; y != r.to; y += r.s) {
    const bool first_row = !pass.started;
    pass.started = true;
    if (diagonals)
      r.combine ? sweep_row<Ops, true, true>(f, r.s, y, first_row, pass, sink, context)
                : sweep_row<Ops, true, false>(f, r.s, y, first_row, pass, sink, context);
    else
      r.combine ? sweep_row<Ops, false, true>(f, r.s, y, first_row, pass, sink, context)
                : sweep_row<Ops, false, false>(f, r.s, y, first_row, pass, sink, context);
  }
}

// The sweep in 8-bit lanes. With the predecessor's minimum m taken out first,
//   L_r(p, d) = C(p, d) + min(min(L_r(p-r, d), L_r(p-r, d-+1) + P1) - m, P2'),
// every term stays below kMaxCost + P2 <= 255: the minimum's subtraction never wraps
// (every L_r(p-r, .) >= m), and P1's addition may saturate at 255 only where L_r(p-r, d)
// <= 255 wins the min anyway. So it is the 16-bit sweep's arithmetic, value for value.
// Policy B supplies the lanes (B::L of them: sgm_avx512.cpp's Avx512Bytes, sgm_avx2.cpp's
// Avx2Bytes); the sentinel is 255.
namespace bytes {

constexpr std::uint8_t kSentinel = 0xff;
constexpr int kAhead = 16;  // pixels: how far ahead the stored sums are prefetched

// One path's step: predecessor `here` with neighbours `near` (the min of d - 1 and d + 1).
template <class B, class V>
[[gnu::always_inline]] inline V step(V c, V here, V near, V m, V p1, V p2) {
  return B::add(c, B::min(B::subs(B::min(here, B::adds(near, p1)), m), p2));
}

// The byte sweep's state, in the Pass's buffers. rows[which][x + 1][i]: per row (which:
// previous, current), pixel (x = -1 .. width; -1 and width stay zero) and path i (0:
// diagonal behind, 1: straight, 2: diagonal ahead), a slot of L sentinels and n values,
// and after the last slot L more sentinels. So the predecessors of path i lie at fixed
// offsets from one pointer per row. mins[which][x + 1][4]: each path's minimum (3 used).
// p2[x][4]: the row's P2' for paths 0 .. 2 and the path along the row.
struct ByteRows {
  std::uint8_t *rows, *mins, *along, *p2;
  std::uint16_t* total;
};

// A row of slots as a sweep's first row reads them: sentinels and zero values.
template <int L>
void clear_row(std::uint8_t* row, int w, int stride) {
  for (std::size_t slot = 0; slot < 3 * std::size_t(w + 2); ++slot) {
    std::fill(row + slot * stride, row + slot * stride + L, kSentinel);
    std::fill(row + slot * stride + L, row + (slot + 1) * stride, std::uint8_t(0));
  }
}

// One row of one sweep in direction kS; kChunks = n / L, or 0 where only known at run time.
template <class B, int kS, int kChunks, bool kDiagonals, bool kCombine>
void sweep_row(const Frame& f, int y, bool first_row, const ByteRows& b, int& current,
               RowSink sink, void* context) {
  using V = typename B::V;
  constexpr int L = B::L;
  const int w = f.width, n = kChunks > 0 ? kChunks * L : f.n, chunks = n / L, stride = n + L;
  const std::size_t pixel = 3 * std::size_t(stride), block = std::size_t(w + 2) * pixel;
  const int cur = current, prev = cur ^ 1;
  if (first_row) {
    // The paths start here: their predecessors are zero (L_r = C).
    clear_row<L>(b.rows + prev * block, w, stride);
    std::fill(b.mins + std::size_t(prev) * (w + 2) * 4, b.mins + std::size_t(prev + 1) * (w + 2) * 4,
              std::uint8_t(0));
  }
  const int x0 = kS > 0 ? 0 : w - 1;
  {
    // P2' from the grey-level step along each path (on a first row any value does: the
    // zero predecessors make the min 0).
    const std::uint8_t* grey = f.grey->ptr<std::uint8_t>(y);
    const std::uint8_t* grey_prev = first_row ? grey : f.grey->ptr<std::uint8_t>(y - kS);
    const auto p2 = [&](int a, int b2) { return std::uint8_t(f.p2_by_step[std::abs(a - b2)]); };
    for (int x = 0; x < w; ++x) {
      std::uint8_t* out = b.p2 + 4 * std::size_t(x);
      const int g = grey[x];
      out[0] = x - kS >= 0 && x - kS < w ? p2(g, grey_prev[x - kS]) : std::uint8_t(f.p2_by_step[0]);
      out[1] = p2(g, grey_prev[x]);
      out[2] = x + kS >= 0 && x + kS < w ? p2(g, grey_prev[x + kS]) : std::uint8_t(f.p2_by_step[0]);
      out[3] = x == x0 ? std::uint8_t(f.p2_by_step[0]) : p2(g, grey[x - kS]);
    }
  }
  const std::size_t left_row = std::size_t(y) * w;
  const std::size_t right_row = std::size_t(y) * f.right_stride + f.pad + w - 1 + f.min_disparity;
  const V sentinel = B::set1(kSentinel), p1 = B::set1(f.p1), zeros = B::zero();
  // Path i's predecessor, from the previous row's slot of this pixel's path 0.
  const std::ptrdiff_t from[3] = {-kS * std::ptrdiff_t(pixel), std::ptrdiff_t(stride),
                                  kS * std::ptrdiff_t(pixel) + 2 * stride};

  const std::uint8_t* before_row = b.rows + prev * block + std::size_t(x0 + 1) * pixel + L;
  std::uint8_t* row = b.rows + cur * block + std::size_t(x0 + 1) * pixel + L;
  const std::uint8_t* mins_before = b.mins + (std::size_t(prev) * (w + 2) + x0 + 1) * 4;
  std::uint8_t* mins = b.mins + (std::size_t(cur) * (w + 2) + x0 + 1) * 4;
  // The row's first pixel starts the path along it (with one chunk, in a register).
  if constexpr (kChunks != 1) std::fill(b.along, b.along + 2 * std::size_t(n), std::uint8_t(0));
  V along_m = zeros, along_here = zeros;
  for (int x = x0, a = 1; x >= 0 && x < w; x += kS, a ^= 1, before_row += kS * std::ptrdiff_t(pixel),
           row += kS * std::ptrdiff_t(pixel), mins_before += 4 * kS, mins += 4 * kS) {
    const V l[4] = {B::set1_16(f.left[0][left_row + x]), B::set1_16(f.left[1][left_row + x]),
                    B::set1_16(f.left[2][left_row + x]), B::set1_16(f.left[3][left_row + x])};
    const std::size_t r0 = right_row - x;
    const int lo = std::max(0, x - f.min_disparity - w + 1), hi = std::min(n - 1, x - f.min_disparity);
    const bool clipped = lo > 0 || hi < n - 1;
    const std::uint8_t* p2 = b.p2 + 4 * std::size_t(x);
    const V along_p2 = B::set1(p2[3]);
    V pm[3], jump[3];
    for (int i = 0; i < 3; ++i) {
      pm[i] = B::set1(mins_before[4 * (i - 1) * kS + i]);
      jump[i] = B::set1(p2[i]);
    }
    const std::uint8_t* along_prev = b.along + (a ^ 1) * n;
    std::uint8_t* along_cur = b.along + a * n;

    V acc_along = sentinel, acc[3] = {sentinel, sentinel, sentinel};
    V before = sentinel, here = kChunks == 1 ? along_here : B::load(along_prev);
    std::uint16_t* const out = kCombine ? b.total + std::size_t(x) * n
                                        : f.sums + (std::size_t(y) * w + x) * n;
    for (int k = 0; k < chunks; ++k) {
      const int d = k * L;
      const V c = B::cost(l, f.right, r0, d, clipped, lo, hi);
      const V after = k + 1 < chunks ? B::load(along_prev + d + L) : sentinel;
      const V v = step<B>(c, here, B::min(B::shift_down(before, here), B::shift_up(here, after)),
                          along_m, p1, along_p2);
      if constexpr (kChunks == 1) along_here = v;
      else B::store(along_cur + d, v);
      acc_along = B::min(acc_along, v);
      V sum_lo = B::widen_lo(v, zeros), sum_hi = B::widen_hi(v, zeros);
      before = here;
      here = after;

      for (int i = 0; i < 3; ++i) {
        if (!kDiagonals && i != 1) continue;
        const std::uint8_t* q = before_row + from[i] + d;
        const V u = step<B>(c, B::load(q), B::min(B::load(q - 1), B::load(q + 1)), pm[i], p1,
                            jump[i]);
        B::store(row + i * stride + d, u);
        acc[i] = B::min(acc[i], u);
        sum_lo = B::add16(sum_lo, B::widen_lo(u, zeros));
        sum_hi = B::add16(sum_hi, B::widen_hi(u, zeros));
      }
      // The sums of disparities d .. d + L / 2 - 1 and the L / 2 after.
      V s0 = B::first_half(sum_lo, sum_hi), s1 = B::second_half(sum_lo, sum_hi);
      if constexpr (kCombine) {
        const std::uint16_t* stored = f.sums + (std::size_t(y) * w + x) * n + d;
        // The stored sums stream in from memory: ask for them kAhead pixels early.
        for (int line = 0; line < L; line += 32)
          __builtin_prefetch(stored + kS * kAhead * n + line);
        s0 = B::add16(s0, B::load(stored));
        s1 = B::add16(s1, B::load(stored + L / 2));
        B::store(out + d, s0);
        B::store(out + d + L / 2, s1);
      } else {
        // Read back by the other sweep long after: past the caches.
        B::stream(out + d, s0);
        B::stream(out + d + L / 2, s1);
      }
    }
    along_m = B::hmin_broadcast(acc_along);
    for (int i = 0; i < 3; ++i)
      if (kDiagonals || i == 1) mins[i] = B::hmin(acc[i]);
  }
  current = prev;
  if constexpr (kCombine) sink(context, y, b.total);
}

template <class B, int kS, int kChunks>
void sweep_rows(const Frame& f, bool diagonals, const Rows& r, Pass& pass, const ByteRows& b,
                RowSink sink, void* context) {
  const auto row = diagonals ? (r.combine ? &sweep_row<B, kS, kChunks, true, true> : &sweep_row<B, kS, kChunks, true, false>)
                             : (r.combine ? &sweep_row<B, kS, kChunks, false, true> : &sweep_row<B, kS, kChunks, false, false>);
  for (int y = r.from; y != r.to; y += kS) {
    const bool first_row = !pass.started;
    pass.started = true;
    row(f, y, first_row, b, pass.current, sink, context);
  }
}

// The byte sweep with the lanes of policy B (see sgm_avx512.cpp's Avx512Bytes).
template <class B>
void sweep(const Frame& f, bool diagonals, const Rows& r, Pass& pass, RowSink sink, void* context) {
  constexpr int L = B::L;
  const int w = f.width, n = f.n, stride = n + L;
  const std::size_t block = std::size_t(w + 2) * 3 * stride;
  // Byte lanes in the Pass's 16-bit buffers: the two rows of slots and L sentinels after
  // them, the along path's two pixels, each pixel's P2'; the minima in its vector.
  const auto as_bytes = [](Buffer& buffer, std::size_t count) {
    return reinterpret_cast<std::uint8_t*>(buffer.get((count + 1) / 2));
  };
  ByteRows b{as_bytes(pass.rows, 2 * block + L), nullptr, as_bytes(pass.along, 2 * std::size_t(n)),
             as_bytes(pass.zero, 4 * std::size_t(w)), pass.total.get(std::size_t(w) * n)};
  if (pass.laid_out_width != w || pass.laid_out_stride != stride || pass.laid_out_lane != 1) {
    clear_row<L>(b.rows, w, stride);
    clear_row<L>(b.rows + block, w, stride);
    std::fill(b.rows + 2 * block, b.rows + 2 * block + L, kSentinel);
    pass.mins.assign(std::size_t(4) * (w + 2), 0);  // 8 (w + 2) bytes, as two rows of 4 per pixel
    pass.laid_out_width = w;
    pass.laid_out_stride = stride;
    pass.laid_out_lane = 1;
  }
  b.mins = reinterpret_cast<std::uint8_t*>(pass.mins.data());
  const bool one = n == L;
  if (r.s > 0) one ? sweep_rows<B, +1, 1>(f, diagonals, r, pass, b, sink, context)
               : sweep_rows<B, +1, 0>(f, diagonals, r, pass, b, sink, context);
  else one ? sweep_rows<B, -1, 1>(f, diagonals, r, pass, b, sink, context)
           : sweep_rows<B, -1, 0>(f, diagonals, r, pass, b, sink, context);
  B::fence();  // the streamed sums are seen by the other sweep's thread
}

}  // namespace bytes

}  // namespace
}  // namespace mxr::stereo::sgm
