// The block matcher's loops over disparities in AVX2 (this file is compiled with -mavx2
// and only called when the CPU has it): 16 disparities per 256-bit register of 16-bit
// costs; the winner comes from vertical mins and SSE4.1's minpos, without branches.
#include <immintrin.h>

#include "nodes/stereo/block_match_kernel.hpp"

namespace mxr::stereo::kernel {
namespace {

struct Avx2Ops {
  using T = std::uint16_t;

  static __m256i load(const T* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
  static void store(T* p, __m256i v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v); }
  static __m256i absdiff16(__m128i l, const std::uint8_t* r) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r));
    return _mm256_cvtepu8_epi16(_mm_or_si128(_mm_subs_epu8(l, v), _mm_subs_epu8(v, l)));
  }

  // As LoopOps::update, one chunk of disparities at a time so that the window sum stays
  // in a register along the run.
  static void update(const std::uint8_t* la, const std::uint8_t* ls, const std::uint8_t* ra,
                     const std::uint8_t* rs, T* col, int x0, int count, int old_from, int w,
                     T* sad, int n) {
    for (int d = 0; d < n; d += 16) {
      __m256i s = load(sad + d);
      T* cx = col + std::size_t(x0) * n + d;
      for (int i = 0; i < count; ++i, cx += n) {
        const int xc = x0 + i;
        const __m256i in = absdiff16(_mm_set1_epi8(static_cast<char>(la[xc])), ra + (d - xc));
        const __m256i out = absdiff16(_mm_set1_epi8(static_cast<char>(ls[xc])), rs + (d - xc));
        const __m256i c = _mm256_add_epi16(load(cx), _mm256_sub_epi16(in, out));
        store(cx, c);
        s = _mm256_add_epi16(s, c);
        if (xc >= old_from) s = _mm256_sub_epi16(s, load(cx - std::size_t(w) * n));
        store(sad + std::size_t(i + 1) * n + d, s);
      }
    }
  }

  static __m128i hmin(__m256i v) {
    return _mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1)));
  }
  static __m256i lanes(int d) {
    return _mm256_add_epi16(_mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                            _mm256_set1_epi16(static_cast<short>(d)));
  }

  // The lowest disparity holding the lowest cost: the first set bit of the first chunk
  // whose lanes equal the minimum (two mask bits per 16-bit lane).
  static int winner(const T* sad, int n, T& best_cost) {
    __m256i m = load(sad);
    for (int d = 16; d < n; d += 16) m = _mm256_min_epu16(m, load(sad + d));
    best_cost = static_cast<T>(_mm_extract_epi16(hmin(m), 0));
    const __m256i bc = _mm256_set1_epi16(static_cast<short>(best_cost));
    int first = n;
    for (int d = n - 16; d >= 0; d -= 16) {
      const auto at = static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi16(load(sad + d), bc)));
      first = at ? d + __builtin_ctz(at) / 2 : first;
    }
    return first;
  }

  static bool unique(const T* sad, int n, T t, int best) {
    const __m256i vt = _mm256_set1_epi16(static_cast<short>(t));
    const __m256i from = _mm256_set1_epi16(static_cast<short>(best - 1)), two = _mm256_set1_epi16(2);
    __m256i close = _mm256_setzero_si256();
    for (int d = 0; d < n; d += 16) {
      const __m256i s = load(sad + d);
      const __m256i at_most = _mm256_cmpeq_epi16(_mm256_min_epu16(s, vt), s);
      // d - best + 1 in 0..2 (unsigned) marks the best and its neighbours.
      const __m256i off = _mm256_sub_epi16(lanes(d), from);
      const __m256i near = _mm256_cmpeq_epi16(_mm256_min_epu16(off, two), off);
      close = _mm256_or_si256(close, _mm256_andnot_si256(near, at_most));
    }
    return _mm256_testz_si256(close, close);
  }
};

}  // namespace

void match_rows_avx2(const BlockMatchParams& p, const Frame& f, Band<std::uint16_t>& b, int y0,
                     int y1) {
  match_rows<std::uint16_t, Avx2Ops>(p, f, b, y0, y1);
}
void match_rows_avx2(const BlockMatchParams& p, const Frame& f, Band<std::uint32_t>& b, int y0,
                     int y1) {
  match_rows<std::uint32_t, LoopOps<std::uint32_t>>(p, f, b, y0, y1);
}

}  // namespace mxr::stereo::kernel
