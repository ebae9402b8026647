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

// The byte sweep's lanes in AVX-512: 64 disparities a register.
struct Avx512Bytes {
  using V = __m512i;
  static constexpr int L = 64;

  static V zero() { return _mm512_setzero_si512(); }
  static V set1(int a) { return _mm512_set1_epi8(static_cast<char>(a)); }
  static V set1_16(std::uint16_t a) { return Avx512Ops::set1(a); }
  static V load(const void* p) { return _mm512_loadu_si512(p); }
  static void store(void* p, V a) { _mm512_storeu_si512(p, a); }
  static void stream(std::uint16_t* p, V a) { _mm512_stream_si512(reinterpret_cast<V*>(p), a); }
  static void fence() { _mm_sfence(); }
  static V min(V a, V b) { return _mm512_min_epu8(a, b); }
  static V add(V a, V b) { return _mm512_add_epi8(a, b); }
  static V adds(V a, V b) { return _mm512_adds_epu8(a, b); }
  static V subs(V a, V b) { return _mm512_subs_epu8(a, b); }
  static V add16(V a, V b) { return _mm512_add_epi16(a, b); }
  // [before[63], here[0 .. 62]] and [here[1 .. 63], after[0]]: alignr works per 128-bit
  // lane, so each takes the byte crossing into a lane from a register shifted by one lane.
  static V shift_down(V before, V here) {
    return _mm512_alignr_epi8(here, _mm512_alignr_epi64(here, before, 6), 15);
  }
  static V shift_up(V here, V after) {
    return _mm512_alignr_epi8(_mm512_alignr_epi64(after, here, 2), here, 1);
  }
  // The minimum of the 64 lanes in the low word.
  static __m128i minimum(V a) {
    const __m256i m = _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1));
    __m128i q = _mm_min_epu8(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
    q = _mm_min_epu8(q, _mm_srli_epi16(q, 8));
    return _mm_minpos_epu16(q);
  }
  static std::uint8_t hmin(V a) { return static_cast<std::uint8_t>(_mm_cvtsi128_si32(minimum(a))); }
  static V hmin_broadcast(V a) { return _mm512_broadcastb_epi8(minimum(a)); }
  // 16-bit lanes from bytes, by 128-bit lane (unpack): words [0..7] [16..23] ... in widen_lo.
  static V widen_lo(V a, V zero) { return _mm512_unpacklo_epi8(a, zero); }
  static V widen_hi(V a, V zero) { return _mm512_unpackhi_epi8(a, zero); }
  // Back in lane order: words 0 .. 31 and 32 .. 63.
  static V first_half(V lo, V hi) {
    return _mm512_permutex2var_epi64(lo, _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11), hi);
  }
  static V second_half(V lo, V hi) {
    return _mm512_permutex2var_epi64(lo, _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15), hi);
  }
  // The costs of disparities d .. d + 63 of a pixel: two 16-bit halves, packed to bytes
  // (packus interleaves the halves by 128-bit lane; the permutation puts them back).
  static V cost(const V (&l)[4], const std::uint16_t* const (&r)[4], std::size_t at, int d,
                bool clipped, int lo, int hi) {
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
};

}  // namespace

void sweep_avx512_bytes(const Frame& f, bool diagonals, const Rows& r, Pass& pass, RowSink sink,
                        void* context) {
  bytes::sweep<Avx512Bytes>(f, diagonals, r, pass, sink, context);
}

// 16 pixels at a time: the three sums around each winner from two gathers of 32-bit
// words (t[d - 1] | t[d] << 16 and t[d] | t[d + 1] << 16, never past the pixel's sums),
// then fit_baseline's float arithmetic, operation for operation.
void fit_avx512(const FitRow& r) {
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i zero = _mm512_setzero_si512(), one = _mm512_set1_epi32(1), low = _mm512_set1_epi32(0xffff);
  const __m512 two = _mm512_set1_ps(2), sixteen = _mm512_set1_ps(16), half = _mm512_set1_ps(0.5f);
  for (int x = 0; x < r.width; x += 16) {
    const __mmask16 in = r.width - x >= 16 ? __mmask16(0xffff) : __mmask16((1u << (r.width - x)) - 1);
    const __m512i bd = _mm512_cvtepi16_epi32(_mm256_maskz_loadu_epi16(in, r.best + x));
    __m512 shift = _mm512_setzero_ps();
    if (r.mode != Subpixel::None) {
      const __mmask16 inside = _mm512_mask_cmpgt_epi32_mask(in, bd, zero) &
                               _mm512_cmplt_epi32_mask(bd, _mm512_set1_epi32(r.n - 1));
      const __m512i at = _mm512_add_epi32(
          _mm512_mullo_epi32(_mm512_add_epi32(_mm512_set1_epi32(x), lane), _mm512_set1_epi32(r.n)), bd);
      const __m512i before = _mm512_mask_i32gather_epi32(zero, inside, _mm512_sub_epi32(at, one), r.total, 2);
      const __m512i after = _mm512_mask_i32gather_epi32(zero, inside, at, r.total, 2);
      const __m512 cm = _mm512_cvtepi32_ps(_mm512_and_si512(before, low));
      const __m512 c = _mm512_cvtepi32_ps(_mm512_srli_epi32(before, 16));
      const __m512 cp = _mm512_cvtepi32_ps(_mm512_srli_epi32(after, 16));
      const __m512 denom =
          r.mode == Subpixel::Parabola
              ? _mm512_mul_ps(two, _mm512_add_ps(_mm512_sub_ps(cm, _mm512_mul_ps(two, c)), cp))
              : _mm512_mul_ps(two, _mm512_sub_ps(_mm512_max_ps(cm, cp), c));
      const __mmask16 fit = inside & _mm512_cmp_ps_mask(denom, _mm512_setzero_ps(), _CMP_GT_OQ);
      shift = _mm512_maskz_div_ps(fit, _mm512_sub_ps(cm, cp), denom);
    }
    const __m512 v = _mm512_mul_ps(
        _mm512_add_ps(_mm512_cvtepi32_ps(_mm512_add_epi32(bd, _mm512_set1_epi32(r.min_disparity))), shift),
        sixteen);
    __m512i whole = _mm512_cvttps_epi32(v);
    const __m512 frac = _mm512_sub_ps(v, _mm512_cvtepi32_ps(whole));
    whole = _mm512_mask_add_epi32(whole, _mm512_cmp_ps_mask(frac, half, _CMP_GE_OQ), whole, one);
    whole = _mm512_mask_sub_epi32(whole, _mm512_cmp_ps_mask(frac, _mm512_sub_ps(_mm512_setzero_ps(), half), _CMP_LE_OQ),
                                  whole, one);
    const __mmask16 none = _mm512_cmplt_epi32_mask(bd, zero);
    whole = _mm512_mask_mov_epi32(whole, none, _mm512_set1_epi32(r.none));
    _mm256_mask_storeu_epi16(r.out + x, in, _mm512_cvtepi32_epi16(whole));
  }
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
  constexpr int n = 32 * kChunks;
  const __m512i two = Ops::set1(2), no_cost = Ops::set1(0xffff), no_disp = _mm512_setzero_si512();
  const __mmask32 last = __mmask32(1) << 31;
  // Lane d of chunk k: right index first + k * 32 + d, first = that of pixel x, d = 0.
  __m512i cost[kChunks], disp[kChunks];
  for (int k = 0; k < kChunks; ++k) {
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
    for (int k = 0; k < kChunks; ++k) {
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
      _mm512_mask_storeu_epi16(out_cost, last, cost[kChunks - 1]);
      _mm512_mask_storeu_epi16(out_disp, last, disp[kChunks - 1]);
      for (int k = kChunks - 1; k >= 0; --k) {
        cost[k] = Ops::shift_down(k > 0 ? cost[k - 1] : no_cost, cost[k]);
        disp[k] = Ops::shift_down(k > 0 ? disp[k - 1] : no_disp, disp[k]);
      }
    } else {
      for (int k = 0; k < kChunks; ++k) {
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
