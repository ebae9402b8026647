// The semi-global matcher's sweeps in AVX2 (this file is compiled with -mavx2 and only
// called when the CPU has it): 16 disparities per register in 16-bit lanes, or 32 in
// 8-bit lanes where P2 allows; the census Hamming distance from a nibble lookup (pshufb)
// per byte.
#include <immintrin.h>

#include "nodes/stereo/sgm_kernel.hpp"

namespace mxr::stereo::sgm {
namespace {

struct Avx2Ops {
  using V = __m256i;
  static constexpr int kLanes = 16;

  static V set1(std::uint16_t a) { return _mm256_set1_epi16(static_cast<short>(a)); }
  static V load(const std::uint16_t* p) { return _mm256_loadu_si256(reinterpret_cast<const V*>(p)); }
  static V loadu(const std::uint16_t* p) { return load(p); }
  static void store(std::uint16_t* p, V a) { _mm256_storeu_si256(reinterpret_cast<V*>(p), a); }
  static V add(V a, V b) { return _mm256_add_epi16(a, b); }
  static V sub(V a, V b) { return _mm256_sub_epi16(a, b); }
  static V min(V a, V b) { return _mm256_min_epu16(a, b); }
  // [before[15], here[0 .. 14]] and [here[1 .. 15], after[0]].
  static V shift_down(V before, V here) {
    return _mm256_alignr_epi8(here, _mm256_permute2x128_si256(before, here, 0x21), 14);
  }
  static V shift_up(V here, V after) {
    return _mm256_alignr_epi8(_mm256_permute2x128_si256(here, after, 0x21), here, 2);
  }
  static std::uint16_t hmin(V a) {
    const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
    return static_cast<std::uint16_t>(_mm_extract_epi16(_mm_minpos_epu16(m), 0));
  }
  // Bits per byte of a ^ b, from a table of the 16 nibbles.
  static V byte_bits(V a, const std::uint16_t* b) {
    const V table = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1,
                                     2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
    const V nibble = _mm256_set1_epi8(0x0f), v = _mm256_xor_si256(a, load(b));
    return _mm256_add_epi8(_mm256_shuffle_epi8(table, _mm256_and_si256(v, nibble)),
                           _mm256_shuffle_epi8(table, _mm256_and_si256(_mm256_srli_epi16(v, 4), nibble)));
  }
  static V cost(V l0, V l1, V l2, V l3, const std::uint16_t* r0, const std::uint16_t* r1,
                const std::uint16_t* r2, const std::uint16_t* r3) {
    // Per byte at most 4 * 8; then the two bytes of each lane added.
    const V bytes = _mm256_add_epi8(_mm256_add_epi8(byte_bits(l0, r0), byte_bits(l1, r1)),
                                    _mm256_add_epi8(byte_bits(l2, r2), byte_bits(l3, r3)));
    return _mm256_maddubs_epi16(bytes, _mm256_set1_epi8(1));
  }
  // Lanes d .. d + 15 outside lo .. hi take `value`.
  static V outside(V c, V value, int d, int lo, int hi) {
    const V index = _mm256_add_epi16(_mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                      _mm256_set1_epi16(static_cast<short>(d)));
    const V out = _mm256_or_si256(_mm256_cmpgt_epi16(_mm256_set1_epi16(static_cast<short>(lo)), index),
                                  _mm256_cmpgt_epi16(index, _mm256_set1_epi16(static_cast<short>(hi))));
    return _mm256_blendv_epi8(c, value, out);
  }
};

// The byte sweep's lanes in AVX2: 32 disparities a register (see sgm_avx512.cpp's
// Avx512Bytes for what each does).
struct Avx2Bytes {
  using V = __m256i;
  static constexpr int L = 32;

  static V zero() { return _mm256_setzero_si256(); }
  static V set1(int a) { return _mm256_set1_epi8(static_cast<char>(a)); }
  static V set1_16(std::uint16_t a) { return Avx2Ops::set1(a); }
  static V load(const void* p) { return _mm256_loadu_si256(static_cast<const V*>(p)); }
  static void store(void* p, V a) { _mm256_storeu_si256(static_cast<V*>(p), a); }
  static void stream(std::uint16_t* p, V a) { _mm256_stream_si256(reinterpret_cast<V*>(p), a); }
  static void fence() { _mm_sfence(); }
  static V min(V a, V b) { return _mm256_min_epu8(a, b); }
  static V add(V a, V b) { return _mm256_add_epi8(a, b); }
  static V adds(V a, V b) { return _mm256_adds_epu8(a, b); }
  static V subs(V a, V b) { return _mm256_subs_epu8(a, b); }
  static V add16(V a, V b) { return _mm256_add_epi16(a, b); }
  static V shift_down(V before, V here) {
    return _mm256_alignr_epi8(here, _mm256_permute2x128_si256(before, here, 0x21), 15);
  }
  static V shift_up(V here, V after) {
    return _mm256_alignr_epi8(_mm256_permute2x128_si256(here, after, 0x21), here, 1);
  }
  static __m128i minimum(V a) {
    __m128i q = _mm_min_epu8(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
    q = _mm_min_epu8(q, _mm_srli_epi16(q, 8));
    return _mm_minpos_epu16(q);
  }
  static std::uint8_t hmin(V a) { return static_cast<std::uint8_t>(_mm_cvtsi128_si32(minimum(a))); }
  static V hmin_broadcast(V a) { return _mm256_broadcastb_epi8(minimum(a)); }
  static V widen_lo(V a, V zero) { return _mm256_unpacklo_epi8(a, zero); }
  static V widen_hi(V a, V zero) { return _mm256_unpackhi_epi8(a, zero); }
  static V first_half(V lo, V hi) { return _mm256_permute2x128_si256(lo, hi, 0x20); }
  static V second_half(V lo, V hi) { return _mm256_permute2x128_si256(lo, hi, 0x31); }
  static V cost(const V (&l)[4], const std::uint16_t* const (&r)[4], std::size_t at, int d,
                bool clipped, int lo, int hi) {
    V c0 = Avx2Ops::cost(l[0], l[1], l[2], l[3], r[0] + at + d, r[1] + at + d, r[2] + at + d,
                         r[3] + at + d);
    V c1 = Avx2Ops::cost(l[0], l[1], l[2], l[3], r[0] + at + d + 16, r[1] + at + d + 16,
                         r[2] + at + d + 16, r[3] + at + d + 16);
    if (clipped) {
      const V max_cost = Avx2Ops::set1(kMaxCost);
      c0 = Avx2Ops::outside(c0, max_cost, d, lo, hi);
      c1 = Avx2Ops::outside(c1, max_cost, d + 16, lo, hi);
    }
    // packus interleaves the halves by 128-bit lane: qwords 0 2 1 3 back in order.
    return _mm256_permute4x64_epi64(_mm256_packus_epi16(c0, c1), 0xd8);
  }
};

}  // namespace

void sweep_avx2_bytes(const Frame& f, bool diagonals, const Rows& rows, Pass& pass,
                      RowSink sink, void* context) {
  bytes::sweep<Avx2Bytes>(f, diagonals, rows, pass, sink, context);
}

void sweep_avx2(const Frame& f, bool diagonals, const Rows& rows, Pass& pass, RowSink sink,
                void* context) {
  sweep<Avx2Ops>(f, diagonals, rows, pass, sink, context);
}

void winners_avx2(const WinnerRow& r) { winners<U16x16>(r); }

}  // namespace mxr::stereo::sgm
