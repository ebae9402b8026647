// stereo.sgm — mxr's semi-global matcher (Hirschmueller, "Stereo Processing by Semiglobal
// Matching and Mutual Information", PAMI 2008), with the census cost of Hirschmueller &
// Scharstein (PAMI 2009) in place of mutual information.
//
//   cost        Hamming distance of 9x7 census transforms (0..63 per pixel and disparity)
//   aggregation L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d+-1) + P1,
//                                         min_k L_r(p-r, k) + P2') - min_k L_r(p-r, k)
//               along 8 (or 4) straight paths r, S = sum_r L_r; P2' = max(P1 + 1,
//               P2 / (1 + |I(p) - I(p-r)| / p2_gradient)) so that steps are cheaper
//               across intensity edges (Hirschmueller 2008, eq. 12's motivation)
//   winner      argmin_d S(p, d), uniqueness ratio, parabola or equiangular sub-pixel fit
//   left-right  the right view's winners come from the same S (d_R(q) = argmin_d S(q + d, d))
//   post        speckle removal; holes filled as in Hirschmueller 2008 (4.3): pixels that
//               fail the left-right check because they are occluded (the right view sees
//               something nearer) take the second-lowest of the disparities found along 8
//               directions (the background), mismatches take the median of them; then a
//               3x3 median
//
// The left pixel (x, y) matches the right pixel (x - d, y), d = min_disparity + 0 ..
// num_disparities - 1; candidates outside the right image cost the census maximum.
// Memory: no cost volume (each sweep computes the census cost where it uses it); the sums
// of the sweep that reaches a row first, 2 bytes per pixel and disparity on any thread
// count (546 MB for 1282x1110 with 192 disparities); the census, 8 bytes per pixel and
// view; per sweep two rows of path costs, 6 x 2 bytes per pixel and disparity (6 x 1 in
// the 8-bit lanes of the AVX2 and AVX-512 sweeps, taken when num_disparities is a
// multiple of 32 and p2 <= 192, so that path costs fit a byte).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "nodes/stereo/block_match.hpp"

namespace mxr::stereo {

enum class HoleFill { None, Hirschmueller };

struct SgmParams {
  int num_disparities = 64;
  int min_disparity = 0;
  int p1 = 7;            // penalty for a 1 px disparity step, census-cost units
  int p2 = 100;          // penalty for a larger step where the image is flat
  int p2_gradient = 8;   // grey-level step that halves P2 (0 = constant P2)
  int paths = 8;         // 8 or 4
  int uniqueness_ratio = 5;
  int lr_check = 1;      // max |dL - dR| px; < 0 = off (and no hole classes)
  int speckle_window = 100;
  int speckle_range = 2;
  HoleFill fill = HoleFill::Hirschmueller;
  bool median = true;    // 3x3 median after filling
  Subpixel subpixel = Subpixel::Parabola;
  int threads = 1;       // 2 runs the forward and backward paths at once
};

// "" when the params are usable, else what is wrong.
std::string check(const SgmParams& p);

class SemiGlobalMatcher {
 public:
  // Throws mxr::Error when check(params) fails or `simd` is not supported by this CPU.
  // Avx512 (BW + BITALG) needs num_disparities a multiple of 32; otherwise the matcher
  // runs the AVX2 sweeps.
  explicit SemiGlobalMatcher(const SgmParams& params, Simd simd = Simd::Auto);
  ~SemiGlobalMatcher();
  SemiGlobalMatcher(const SemiGlobalMatcher&) = delete;
  SemiGlobalMatcher& operator=(const SemiGlobalMatcher&) = delete;

  // left, right: CV_8UC1, same size. disparity: CV_32FC1 (left view, NaN = none).
  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity);

  const SgmParams& params() const;
  Simd simd() const;  // the instruction set asked for (Auto resolved)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mxr::stereo
