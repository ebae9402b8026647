// The block matcher's loops over disparities in AVX-512 (BW + VL; this file is compiled
// with -mavx512bw -mavx512vl and only called when the CPU has them and num_disparities is
// a multiple of 32): 32 disparities per 512-bit register of 16-bit costs, compares into
// mask registers.
#include <immintrin.h>

#include "nodes/stereo/block_match_kernel.hpp"

namespace mxr::stereo::kernel {
namespace {

struct Avx512Ops {
  using T = std::uint16_t;

  static __m512i load(const T* p) { return _mm512_loadu_si512(p); }
  static void store(T* p, __m512i v) { _mm512_storeu_si512(p, v); }
  static __m512i absdiff32(__m256i l, const std::uint8_t* r) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(r));
    return _mm512_cvtepu8_epi16(_mm256_or_si256(_mm256_subs_epu8(l, v), _mm256_subs_epu8(v, l)));
  }
  static __m512i lanes(int d) {
    alignas(64) static const std::uint16_t index[32] = {0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  10,
                                                        11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21,
                                                        22, 23, 24, 25, 26, 27, 28, 29, 30, 31};
    return _mm512_add_epi16(_mm512_load_si512(index), _mm512_set1_epi16(static_cast<short>(d)));
  }
  static T hmin(__m512i v) {
    const __m256i m = _mm256_min_epu16(_mm512_maskz_extracti64x4_epi64(0xff, v, 0),
                                       _mm512_maskz_extracti64x4_epi64(0xff, v, 1));
    return static_cast<T>(_mm_extract_epi16(
        _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1))), 0));
  }

  // As LoopOps::update, one chunk of disparities at a time so that the window sum stays
  // in a register along the run.
  static void update(const std::uint8_t* la, const std::uint8_t* ls, const std::uint8_t* ra,
                     const std::uint8_t* rs, T* col, int x0, int count, int old_from, int w,
                     T* sad, int n) {
    for (int d = 0; d < n; d += 32) {
      __m512i s = load(sad + d);
      T* cx = col + std::size_t(x0) * n + d;
      for (int i = 0; i < count; ++i, cx += n) {
        const int xc = x0 + i;
        const __m512i in = absdiff32(_mm256_set1_epi8(static_cast<char>(la[xc])), ra + (d - xc));
        const __m512i out = absdiff32(_mm256_set1_epi8(static_cast<char>(ls[xc])), rs + (d - xc));
        const __m512i c = _mm512_add_epi16(load(cx), _mm512_sub_epi16(in, out));
        store(cx, c);
        s = _mm512_add_epi16(s, c);
        if (xc >= old_from) s = _mm512_sub_epi16(s, load(cx - std::size_t(w) * n));
        store(sad + std::size_t(i + 1) * n + d, s);
      }
    }
  }

  // The lowest disparity holding the lowest cost: the first set bit of the first chunk
  // whose lanes equal the minimum.
  static int winner(const T* sad, int n, T& best_cost) {
    __m512i m = load(sad);
    for (int d = 32; d < n; d += 32) m = _mm512_min_epu16(m, load(sad + d));
    best_cost = hmin(m);
    const __m512i bc = _mm512_set1_epi16(static_cast<short>(best_cost));
    int first = n;
    for (int d = n - 32; d >= 0; d -= 32) {
      const std::uint32_t at = _mm512_cmpeq_epi16_mask(load(sad + d), bc);
      first = at ? d + __builtin_ctz(at) : first;
    }
    return first;
  }

  static bool unique(const T* sad, int n, T t, int best) {
    const __m512i vt = _mm512_set1_epi16(static_cast<short>(t));
    const __m512i from = _mm512_set1_epi16(static_cast<short>(best - 1)), two = _mm512_set1_epi16(2);
    __mmask32 close = 0;
    for (int d = 0; d < n; d += 32) {
      // d - best + 1 in 0..2 (unsigned) marks the best and its neighbours.
      const __mmask32 near = _mm512_cmple_epu16_mask(_mm512_sub_epi16(lanes(d), from), two);
      close |= _mm512_mask_cmple_epu16_mask(~near, load(sad + d), vt);
    }
    return close == 0;
  }
};

}  // namespace

void match_rows_avx512(const BlockMatchParams& p, const Frame& f, Band<std::uint16_t>& b, int y0,
                       int y1) {
  match_rows<std::uint16_t, Avx512Ops>(p, f, b, y0, y1);
}

}  // namespace mxr::stereo::kernel
