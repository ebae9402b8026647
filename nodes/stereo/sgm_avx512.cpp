// The semi-global matcher's sweeps in AVX-512 (this file is compiled with AVX-512 BW and
// BITALG and only called when the CPU has them): 32 disparities per register; the census
// Hamming distance from BITALG's 16-bit popcount.
// GCC 12's AVX-512 headers start vectors from _mm512_undefined (deliberately
// uninitialised), which -Wmaybe-uninitialized reports wherever they are inlined.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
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

}  // namespace

void sweep_avx512(const Frame& f, bool diagonals, const Rows& rows, Pass& pass, RowSink sink,
                  void* context) {
  sweep<Avx512Ops>(f, diagonals, rows, pass, sink, context);
}

void winners_avx512(const WinnerRow& r) { winners<U16x32>(r); }

}  // namespace mxr::stereo::sgm
