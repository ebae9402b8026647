// The semi-global matcher's sweeps in AVX-512 (this file is compiled with AVX-512 BW and
// BITALG and only called when the CPU has them): 32 disparities per register in 16-bit
// lanes, or 64 in 8-bit lanes where P2 allows; the census Hamming distance from BITALG's
// 16-bit popcount.
// GCC 12's AVX-512 headers start vectors from _mm512_undefined (deliberately
// uninitialised), which -Wmaybe-uninitialized and -Wuninitialized report wherever they
// are inlined.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>

#include "nodes/stereo/sgm_kernel.hpp"

namespace mxr::stereo::sgm {
namespace {

struct Avx512Ops {
  using V = __m512i;
  static constexpr int kLanes = 32;

  static V set1(std::uint16_t a) { return _mm512_set1_epi16(static_cast<short>(a)); }
  static V load(const std::uint16_t* p) { return _mm512_loadu_si512(p); }
  static V loadu(const std::uint16_t* p) { return _mm512_loadu_si512(p); }
  static void store(std::uint16_t* p, V a) { _mm512_storeu_si512(p, a); }
  static V add(V a, V b) { return _mm512_add_epi16(a, b); }
  static V sub(V a, V b) { return _mm512_sub_epi16(a, b); }
  static V min(V a, V b) { return _mm512_min_epu16(a, b); }
  static V index(int first) {
    alignas(64) static const std::uint16_t lanes[32] = {0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  10,
                                                        11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21,
                                                        22, 23, 24, 25, 26, 27, 28, 29, 30, 31};
    return _mm512_add_epi16(_mm512_load_si512(lanes), set1(static_cast<std::uint16_t>(first)));
  }
  // [before[31], here[0 .. 30]] and [here[1 .. 31], after[0]]: lane i picks lane
  // index[i] of (a, b), 32 .. 63 meaning b's.
  static V shift_down(V before, V here) { return _mm512_permutex2var_epi16(before, index(31), here); }
  static V shift_up(V here, V after) { return _mm512_permutex2var_epi16(here, index(1), after); }
  static std::uint16_t hmin(V a) {
    const __m256i m = _mm256_min_epu16(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1));
    const __m128i q = _mm_min_epu16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
    return static_cast<std::uint16_t>(_mm_extract_epi16(_mm_minpos_epu16(q), 0));
  }
  static V cost(V l0, V l1, V l2, V l3, const std::uint16_t* r0, const std::uint16_t* r1,
                const std::uint16_t* r2, const std::uint16_t* r3) {
    return add(add(_mm512_popcnt_epi16(_mm512_xor_si512(l0, load(r0))),
                   _mm512_popcnt_epi16(_mm512_xor_si512(l1, load(r1)))),
               add(_mm512_popcnt_epi16(_mm512_xor_si512(l2, load(r2))),
                   _mm512_popcnt_epi16(_mm512_xor_si512(l3, load(r3)))));
  }
  static V outside(V c, V value, int d, int lo, int hi) {
    const V i = index(d);
    const __mmask32 out = _mm512_cmplt_epi16_mask(i, set1(static_cast<std::uint16_t>(lo))) |
                          _mm512_cmpgt_epi16_mask(i, set1(static_cast<std::uint16_t>(hi)));
    return _mm512_mask_mov_epi16(c, out, value);
  }
};

// The sweep in 8-bit lanes. With the predecessor's minimum m taken out first,
//   L_r(p, d) = C(p, d) + min(min(L_r(p-r, d), L_r(p-r, d-+1) + P1) - m, P2'),
// every term stays below kMaxCost + P2 <= 255: the minimum's subtraction never wraps
// (every L_r(p-r, .) >= m), and P1's addition may saturate at 255 only where L_r(p-r, d)
// <= 255 wins the min anyway. So it is the 16-bit sweep's arithmetic, value for value.
// The same layout in bytes; the sentinel is 255.
namespace bytes {

using V = __m512i;
constexpr int L = 64;
constexpr std::uint8_t kSentinel = 0xff;
constexpr int kAhead = 16;

// [before[63], here[0 .. 62]] and [here[1 .. 63], after[0]]: alignr works per 128-bit
// lane, so each takes the byte crossing into a lane from a register shifted by one lane.
[[gnu::always_inline]] inline V shift_down(V before, V here) {
  return _mm512_alignr_epi8(here, _mm512_alignr_epi64(here, before, 6), 15);
}
[[gnu::always_inline]] inline V shift_up(V here, V after) {
  return _mm512_alignr_epi8(_mm512_alignr_epi64(after, here, 2), here, 1);
}
// The minimum of the 64 lanes in the low word.
[[gnu::always_inline]] inline __m128i hmin(V a) {
  const __m256i m = _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1));
  __m128i q = _mm_min_epu8(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
  q = _mm_min_epu8(q, _mm_srli_epi16(q, 8));
  return _mm_minpos_epu16(q);
}
[[gnu::always_inline]] inline V set1(int a) { return _mm512_set1_epi8(static_cast<char>(a)); }

// The costs of disparities d .. d + 63 of a pixel: two 16-bit halves, packed to bytes
// (packus interleaves the halves by 128-bit lane; the permutation puts them back).
[[gnu::always_inline]] inline V cost(const V (&l)[4], const std::uint16_t* const (&r)[4], std::size_t at, int d, bool clipped,
       int lo, int hi) {
  V c0 = Avx512Ops::cost(l[0], l[1], l[2], l[3], r[0] + at + d, r[1] + at + d, r[2] + at + d,
                         r[3] + at + d);
  V c1 = Avx512Ops::cost(l[0], l[1], l[2], l[3], r[0] + at + d + 32, r[1] + at + d + 32,
                         r[2] + at + d + 32, r[3] + at + d + 32);
  if (clipped) {
    const V max_cost = Avx512Ops::set1(kMaxCost);
    c0 = Avx512Ops::outside(c0, max_cost, d, lo, hi);
    c1 = Avx512Ops::outside(c1, max_cost, d + 32, lo, hi);
  }
  return _mm512_permutexvar_epi64(_mm512_setr_epi64(0, 2, 4, 6, 1, 3, 5, 7),
                                  _mm512_packus_epi16(c0, c1));
}

// One path's step: predecessor `here` with neighbours `near` (the min of d - 1 and d + 1).
[[gnu::always_inline]] inline V step(V c, V here, V near, V m, V p1, V p2) {
  return _mm512_add_epi8(
      c, _mm512_min_epu8(_mm512_subs_epu8(_mm512_min_epu8(here, _mm512_adds_epu8(near, p1)), m), p2));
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
void clear_row(std::uint8_t* row, int w, int stride) {
  for (std::size_t slot = 0; slot < 3 * std::size_t(w + 2); ++slot) {
    std::fill(row + slot * stride, row + slot * stride + L, kSentinel);
    std::fill(row + slot * stride + L, row + (slot + 1) * stride, std::uint8_t(0));
  }
}

// One row of one sweep in direction kS; kChunks = n / L, or 0 where only known at run time.
template <int kS, int kChunks, bool kDiagonals, bool kCombine>
void sweep_row(const Frame& f, int y, bool first_row, const ByteRows& b, int& current,
               RowSink sink, void* context) {
  const int w = f.width, n = kChunks > 0 ? kChunks * L : f.n, chunks = n / L, stride = n + L;
  const std::size_t pixel = 3 * std::size_t(stride), block = std::size_t(w + 2) * pixel;
  const int cur = current, prev = cur ^ 1;
  if (first_row) {
    // The paths start here: their predecessors are zero (L = C).
    clear_row(b.rows + prev * block, w, stride);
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
  const V sentinel = set1(kSentinel), p1 = set1(f.p1), zeros = _mm512_setzero_si512();
  // Words lo[0..7] hi[0..7] lo[8..15] ..., unpacked by 128-bit lane, back in lane order.
  const V first_half = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
  const V second_half = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
  // Path i's predecessor, from the previous row's slot of this pixel's path 0.
  const std::ptrdiff_t from[3] = {-kS * std::ptrdiff_t(pixel), std::ptrdiff_t(stride),
                                  kS * std::ptrdiff_t(pixel) + 2 * stride};

  const std::uint8_t* before_row = b.rows + prev * block + std::size_t(x0 + 1) * pixel + L;
  std::uint8_t* row = b.rows + cur * block + std::size_t(x0 + 1) * pixel + L;
  const std::uint8_t* mins_before = b.mins + (std::size_t(prev) * (w + 2) + x0 + 1) * 4;
  std::uint8_t* mins = b.mins + (std::size_t(cur) * (w + 2) + x0 + 1) * 4;
  std::fill(b.along, b.along + 2 * std::size_t(n), std::uint8_t(0));  // the row's first pixel starts the path
  V along_m = zeros, along_here = zeros;
  for (int x = x0, a = 1; x >= 0 && x < w; x += kS, a ^= 1, before_row += kS * std::ptrdiff_t(pixel),
           row += kS * std::ptrdiff_t(pixel), mins_before += 4 * kS, mins += 4 * kS) {
    const V l[4] = {Avx512Ops::set1(f.left[0][left_row + x]), Avx512Ops::set1(f.left[1][left_row + x]),
                    Avx512Ops::set1(f.left[2][left_row + x]), Avx512Ops::set1(f.left[3][left_row + x])};
    const std::size_t r0 = right_row - x;
    const int lo = std::max(0, x - f.min_disparity - w + 1), hi = std::min(n - 1, x - f.min_disparity);
    const bool clipped = lo > 0 || hi < n - 1;
    const std::uint8_t* p2 = b.p2 + 4 * std::size_t(x);
    const V along_p2 = set1(p2[3]);
    V pm[3], jump[3];
    for (int i = 0; i < 3; ++i) {
      pm[i] = set1(mins_before[4 * (i - 1) * kS + i]);
      jump[i] = set1(p2[i]);
    }
    const std::uint8_t* along_prev = b.along + (a ^ 1) * n;
    std::uint8_t* along_cur = b.along + a * n;

    V acc_along = sentinel, acc[3] = {sentinel, sentinel, sentinel};
    V before = sentinel, here = kChunks == 1 ? along_here : _mm512_loadu_si512(along_prev);
    std::uint16_t* const out = kCombine ? b.total + std::size_t(x) * n
                                        : f.sums + (std::size_t(y) * w + x) * n;
    for (int k = 0; k < chunks; ++k) {
      const int d = k * L;
      const V c = cost(l, f.right, r0, d, clipped, lo, hi);
      const V after = k + 1 < chunks ? _mm512_loadu_si512(along_prev + d + L) : sentinel;
      const V v = step(c, here, _mm512_min_epu8(shift_down(before, here), shift_up(here, after)),
                       along_m, p1, along_p2);
      if constexpr (kChunks == 1) along_here = v;
      else _mm512_storeu_si512(along_cur + d, v);
      acc_along = _mm512_min_epu8(acc_along, v);
      V sum_lo = _mm512_unpacklo_epi8(v, zeros), sum_hi = _mm512_unpackhi_epi8(v, zeros);
      before = here;
      here = after;

      for (int i = 0; i < 3; ++i) {
        if (!kDiagonals && i != 1) continue;
        const std::uint8_t* q = before_row + from[i] + d;
        const V u = step(c, _mm512_loadu_si512(q),
                         _mm512_min_epu8(_mm512_loadu_si512(q - 1), _mm512_loadu_si512(q + 1)),
                         pm[i], p1, jump[i]);
        _mm512_storeu_si512(row + i * stride + d, u);
        acc[i] = _mm512_min_epu8(acc[i], u);
        sum_lo = _mm512_add_epi16(sum_lo, _mm512_unpacklo_epi8(u, zeros));
        sum_hi = _mm512_add_epi16(sum_hi, _mm512_unpackhi_epi8(u, zeros));
      }
      V s0 = _mm512_permutex2var_epi64(sum_lo, first_half, sum_hi);
      V s1 = _mm512_permutex2var_epi64(sum_lo, second_half, sum_hi);
      if constexpr (kCombine) {
        const std::uint16_t* stored = f.sums + (std::size_t(y) * w + x) * n + d;
        // The stored sums stream in from memory: ask for them kAhead pixels early.
        _mm_prefetch(reinterpret_cast<const char*>(stored + kS * kAhead * n), _MM_HINT_T0);
        _mm_prefetch(reinterpret_cast<const char*>(stored + kS * kAhead * n + 32), _MM_HINT_T0);
        s0 = _mm512_add_epi16(s0, _mm512_loadu_si512(stored));
        s1 = _mm512_add_epi16(s1, _mm512_loadu_si512(stored + 32));
        _mm512_storeu_si512(out + d, s0);
        _mm512_storeu_si512(out + d + 32, s1);
      } else {
        // Read back by the other sweep long after: past the caches.
        _mm512_stream_si512(reinterpret_cast<__m512i*>(out + d), s0);
        _mm512_stream_si512(reinterpret_cast<__m512i*>(out + d + 32), s1);
      }
    }
    along_m = _mm512_broadcastb_epi8(hmin(acc_along));
    for (int i = 0; i < 3; ++i)
      if (kDiagonals || i == 1) mins[i] = std::uint8_t(_mm_cvtsi128_si32(hmin(acc[i])));
  }
  current = prev;
  if constexpr (kCombine) sink(context, y, b.total);
}

template <int kS, int kChunks>
void sweep_rows(const Frame& f, bool diagonals, const Rows& r, Pass& pass, const ByteRows& b,
                RowSink sink, void* context) {
  const auto row = diagonals ? (r.combine ? &sweep_row<kS, kChunks, true, true> : &sweep_row<kS, kChunks, true, false>)
                             : (r.combine ? &sweep_row<kS, kChunks, false, true> : &sweep_row<kS, kChunks, false, false>);
  for (int y = r.from; y != r.to; y += kS) {
    const bool first_row = !pass.started;
    pass.started = true;
    row(f, y, first_row, b, pass.current, sink, context);
  }
}

}  // namespace bytes

}  // namespace

void sweep_avx512_bytes(const Frame& f, bool diagonals, const Rows& r, Pass& pass, RowSink sink,
                        void* context) {
  using bytes::L;
  const int w = f.width, n = f.n, stride = n + L;
  const std::size_t block = std::size_t(w + 2) * 3 * stride;
  // Byte lanes in the Pass's 16-bit buffers: the two rows of slots and L sentinels after
  // them, the along path's two pixels, each pixel's P2'; the minima in its vector.
  const auto as_bytes = [](Buffer& buffer, std::size_t count) {
    return reinterpret_cast<std::uint8_t*>(buffer.get((count + 1) / 2));
  };
  bytes::ByteRows b{as_bytes(pass.rows, 2 * block + L), nullptr, as_bytes(pass.along, 2 * std::size_t(n)),
                    as_bytes(pass.zero, 4 * std::size_t(w)), pass.total.get(std::size_t(w) * n)};
  if (pass.laid_out_width != w || pass.laid_out_stride != stride || pass.laid_out_lane != 1) {
    bytes::clear_row(b.rows, w, stride);
    bytes::clear_row(b.rows + block, w, stride);
    std::fill(b.rows + 2 * block, b.rows + 2 * block + L, bytes::kSentinel);
    pass.mins.assign(std::size_t(4) * (w + 2), 0);  // 8 (w + 2) bytes, as two rows of 4 per pixel
    pass.laid_out_width = w;
    pass.laid_out_stride = stride;
    pass.laid_out_lane = 1;
  }
  b.mins = reinterpret_cast<std::uint8_t*>(pass.mins.data());
  const bool one = n == L;
  if (r.s > 0) one ? bytes::sweep_rows<+1, 1>(f, diagonals, r, pass, b, sink, context)
               : bytes::sweep_rows<+1, 0>(f, diagonals, r, pass, b, sink, context);
  else one ? bytes::sweep_rows<-1, 1>(f, diagonals, r, pass, b, sink, context)
           : bytes::sweep_rows<-1, 0>(f, diagonals, r, pass, b, sink, context);
  _mm_sfence();  // the streamed sums are seen by the other sweep's thread
}

// 32 pixels at a time, each plane's 16 bits gathered in a register: a neighbour costs a
// compare and a shift, and the row is stored once per plane.
void census_row_avx512(const cv::Mat& padded, int y, int w, std::uint16_t* const planes[4]) {
  constexpr int kW = 9, kH = 7;
  const std::uint8_t* rows[kH];
  for (int dy = 0; dy < kH; ++dy) rows[dy] = padded.ptr<std::uint8_t>(y + dy);
  const __m512i one = _mm512_set1_epi16(1);
  for (int x = 0; x < w; x += 32) {
    // Masked at the row's end: a full load there would read past the image's last row.
    const __mmask32 in = w - x >= 32 ? ~__mmask32(0) : (__mmask32(1) << (w - x)) - 1;
    const __m256i centre = _mm256_maskz_loadu_epi8(in, rows[kH / 2] + x + kW / 2);
    __m512i acc = _mm512_setzero_si512();
    int bit = 0;
    for (int dy = 0; dy < kH; ++dy)
      for (int dx = 0; dx < kW; ++dx) {
        if (dy == kH / 2 && dx == kW / 2) continue;
        const __mmask32 darker =
            _mm256_cmplt_epu8_mask(_mm256_maskz_loadu_epi8(in, rows[dy] + x + dx), centre);
        const __m512i shifted = _mm512_add_epi16(acc, acc);
        acc = _mm512_mask_add_epi16(shifted, darker, shifted, one);
        if (++bit % 16 == 0 || bit == kW * kH - 1) {
          _mm512_mask_storeu_epi16(planes[(bit - 1) / 16] + x, in, acc);
          acc = _mm512_setzero_si512();
        }
      }
  }
}

void sweep_avx512(const Frame& f, bool diagonals, const Rows& rows, Pass& pass, RowSink sink,
                  void* context) {
  sweep<Avx512Ops>(f, diagonals, rows, pass, sink, context);
}

// The winner search of sgm_kernel.hpp's winners() with AVX-512's compare masks: the first
// lowest lane from a mask's trailing zeros. The right view's minima over the current left
// pixel's candidates stay in registers: they are the previous pixel's shifted by one lane
// (the right index of disparity d falls by one per left pixel), so each pixel stores only
// the one candidate no later pixel reaches, instead of reloading what the pixel before
// it had just stored one lane over (a load that store forwarding cannot serve).
namespace {

// kChunks = n / 32, a constant, so that the windows' arrays are registers.
template <int kChunks>
void winners_in_registers(const WinnerRow& r) {
  using Ops = Avx512Ops;
  constexpr int kMaxChunks = kChunks, chunks = kChunks, n = 32 * kChunks;
  const __m512i two = Ops::set1(2), no_cost = Ops::set1(0xffff), no_disp = _mm512_setzero_si512();
  const __mmask32 last = __mmask32(1) << 31;
  // Lane d of chunk k: right index first + k * 32 + d, first = that of pixel x, d = 0.
  __m512i cost[kMaxChunks], disp[kMaxChunks];
  for (int k = 0; k < chunks; ++k) {
    cost[k] = no_cost;
    disp[k] = no_disp;
  }
  const std::size_t first = std::size_t(r.pad + r.width - 1 + r.min_disparity);
  for (int x = 0; x < r.width; ++x) {
    const std::uint16_t* t = r.total + std::size_t(x) * n;
    __m512i m = Ops::load(t);
    for (int d = 32; d < n; d += 32) m = Ops::min(m, Ops::load(t + d));
    const std::uint16_t bc = Ops::hmin(m);
    const __m512i lowest = Ops::set1(bc);
    int bd = 0;
    for (int d = 0; d < n; d += 32)
      if (const __mmask32 at = _mm512_cmpeq_epu16_mask(Ops::load(t + d), lowest)) {
        bd = d + __builtin_ctz(at);
        break;
      }
    for (int k = 0; k < chunks; ++k) {
      const __m512i v = Ops::load(t + 32 * k);
      const __mmask32 lower = _mm512_cmplt_epu16_mask(v, cost[k]);
      cost[k] = _mm512_mask_mov_epi16(cost[k], lower, v);
      disp[k] = _mm512_mask_mov_epi16(disp[k], lower, Ops::index(32 * k));
    }
    // Candidate n - 1 of pixel x is no later pixel's: store it; then shift for x + 1,
    // whose candidate 0 is new.
    std::uint16_t* out_cost = r.right_cost + (first - x + n - 32);
    std::uint16_t* out_disp = r.right_disp + (first - x + n - 32);
    if (x + 1 < r.width) {
      _mm512_mask_storeu_epi16(out_cost, last, cost[chunks - 1]);
      _mm512_mask_storeu_epi16(out_disp, last, disp[chunks - 1]);
      for (int k = chunks - 1; k >= 0; --k) {
        cost[k] = Ops::shift_down(k > 0 ? cost[k - 1] : no_cost, cost[k]);
        disp[k] = Ops::shift_down(k > 0 ? disp[k - 1] : no_disp, disp[k]);
      }
    } else {
      for (int k = 0; k < chunks; ++k) {
        Ops::store(r.right_cost + (first - x + 32 * k), cost[k]);
        Ops::store(r.right_disp + (first - x + 32 * k), disp[k]);
      }
    }
    r.best[x] = std::int16_t(bd);
    if (r.uniqueness_ratio == 0) continue;
    const __m512i limit = Ops::set1(std::uint16_t(
        std::min<std::uint32_t>(bc + std::uint32_t(bc) * r.uniqueness_ratio / 100, 0xffff)));
    // d - (bd - 1) > 2 in 16 bits: d is neither bd nor next to it.
    const __m512i before = Ops::set1(std::uint16_t(bd - 1));
    for (int d = 0; d < n; d += 32)
      if (_mm512_mask_cmple_epu16_mask(
              _mm512_cmpgt_epu16_mask(Ops::sub(Ops::index(d), before), two), Ops::load(t + d),
              limit)) {
        r.best[x] = -1;
        break;
      }
  }
}

}  // namespace

void winners_avx512(const WinnerRow& r) {
  switch (r.n / 32) {
    case 1: return winners_in_registers<1>(r);
    case 2: return winners_in_registers<2>(r);
    case 3: return winners_in_registers<3>(r);
    case 4: return winners_in_registers<4>(r);
    case 5: return winners_in_registers<5>(r);
    case 6: return winners_in_registers<6>(r);
    case 7: return winners_in_registers<7>(r);
    default: return winners_in_registers<8>(r);
  }
}

}  // namespace mxr::stereo::sgm
