// Speckle removal for disparity maps: the rule of cv::filterSpeckles (Konolige's small
// vision system), the same result, found from runs of pixels instead of pixel by pixel.
//
// A speckle is a 4-connected region in which neighbours differ by at most max_diff and
// that has at most max_size pixels; its pixels are set to `invalid`. Pixels that are
// already `invalid` belong to no region.
//
// How: each row splits into runs (maximal horizontal stretches of connected pixels); a
// run joins the runs above it that it touches through at least one connected vertical
// pair (union-find over runs); regions are the resulting sets, their sizes the sums of
// their runs' lengths. The work per pixel is a few byte comparisons the compiler
// vectorises; the rest is per run, and a smooth map has few runs.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace mxr::stereo {

class SpeckleFilter {
 public:
  // disparity: CV_16SC1, changed in place. Buffers are kept between calls.
  void apply(cv::Mat& disparity, std::int16_t invalid, int max_size, int max_diff);

 private:
  struct Run {
    int x0, x1;  // pixels x0 .. x1 of its row
  };
  std::vector<Run> runs_;
  std::vector<int> parent_, size_;
  std::vector<int> row_first_;  // runs of row y: row_first_[y] .. row_first_[y + 1] - 1
  std::vector<std::uint8_t> valid_, left_, up_;  // per pixel of a row: 0 / 1
};

}  // namespace mxr::stereo
