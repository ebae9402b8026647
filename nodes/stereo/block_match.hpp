// stereo.block_match — mxr's own SAD block matcher (thesis 4.3.1; Konolige's small-vision
// block matcher, as in Bradski & Kaehler ch. 12): prefilter, SAD correspondence search
// along rectified rows, postfilters that eliminate bad matches.
//
//   inputs   left, right   image.bgr8 or image.gray8, rectified, same size
//   outputs  disparity     disparity (float px, left view, invalid = NaN)
//   params   num_disparities (multiple of 16), min_disparity, block_size (odd, 5..41),
//            prefilter (normalized_response | xsobel | none), prefilter_size, prefilter_cap,
//            texture_threshold, uniqueness_ratio, speckle_window, speckle_range,
//            lr_check (max |dL - dR| px, -1 = off), subpixel (equiangular | parabola |
//            none), threads
//
// The left pixel (x, y) matches the right pixel (x - d, y). Pixels whose window or search
// range leaves the image (the left border of width min_disparity + num_disparities - 1
// and block_size / 2 around the edges) have no result, as in cv::StereoBM.
//
// Speed: the SAD of every window comes from running sums (column sums of |L - R| over the
// window's rows, updated by one row in and one row out; window sums along x updated by one
// column in and one out), so the cost is O(1) per pixel and disparity whatever the window.
// Costs are 16-bit where the window's largest SAD fits (32-bit otherwise); the inner loops
// run over disparities, in AVX-512 or AVX2 where the CPU has it (a run-time choice), else
// SSE2.
// Rows are split into bands, one per thread, for the prefilters and the float output as
// well as the matching. The postfilters follow cv::StereoBM's rules (texture, uniqueness,
// the left-right check of its validateDisparity, then speckles), so a configuration
// means the same in both.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace mxr::stereo {

enum class Prefilter { NormalizedResponse, XSobel, None };

// Sub-pixel refinement from the best cost and its two neighbours. Equiangular: two lines
// of equal and opposite slope (the shape of an SAD cost near its minimum; Shimizu &
// Okutomi 2005), as cv::StereoBM does. Parabola: the least-squares quadratic, which on
// SAD pulls estimates towards half pixels.
enum class Subpixel { Equiangular, Parabola, None };

struct BlockMatchParams {
  int num_disparities = 64;
  int min_disparity = 0;
  int block_size = 9;
  Prefilter prefilter = Prefilter::NormalizedResponse;
  int prefilter_size = 9;
  int prefilter_cap = 31;
  // Minimum window sum of texture (|prefiltered - cap|, or |horizontal gradient| with no
  // prefilter); flatter windows give no result.
  int texture_threshold = 10;
  // Reject when another disparity (not the best +-1) costs within this % of the best.
  int uniqueness_ratio = 15;
  int speckle_window = 0;  // max speckle size in px; 0 = off
  int speckle_range = 0;   // max disparity difference inside one speckle, px
  // Left-right check as cv::StereoBM's disp12MaxDiff: a pixel fails when the right pixel it
  // lands on was taken by a cheaper winner more than lr_check px away; < 0 = off.
  int lr_check = -1;
  Subpixel subpixel = Subpixel::Equiangular;
  int threads = 1;
};

// "" when the params are usable, else what is wrong.
std::string check(const BlockMatchParams& p);

// What every matcher checks. check_search_range: "" or what is wrong with the disparity
// range. check_grey_pair: throws mxr::Error, naming `matcher`, unless left and right are
// CV_8UC1 of one size.
std::string check_search_range(int num_disparities, int min_disparity);
void check_grey_pair(const char* matcher, const cv::Mat& left, const cv::Mat& right);

// Instruction sets the matcher's inner loops are compiled for.
// Avx512 (BW + VL) needs 16-bit costs and num_disparities a multiple of 32; otherwise
// the matcher runs the AVX2 loops.
enum class Simd { Auto, Baseline, Avx2, Avx512 };
const char* to_string(Simd simd);

class BlockMatcher {
 public:
  // Throws mxr::Error when check(params) fails or `simd` is not supported by this CPU.
  explicit BlockMatcher(const BlockMatchParams& params, Simd simd = Simd::Auto);
  ~BlockMatcher();
  BlockMatcher(const BlockMatcher&) = delete;
  BlockMatcher& operator=(const BlockMatcher&) = delete;

  // left, right: CV_8UC1 of the same size. disparity: CV_32FC1, reallocated only when
  // its size or type is wrong. Buffers are kept between calls.
  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity);

  const BlockMatchParams& params() const;
  Simd simd() const;  // the instruction set asked for (Auto resolved)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mxr::stereo
