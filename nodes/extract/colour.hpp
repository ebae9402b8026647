// extract.colour: ColourExtractor (thesis 4.2.2, eq. 4.2.3).
//
//   inputs:  image  image.bgr8
//   outputs: mask   mask, 255 where h_min <= H <= h_max (wrapping through red when
//                   h_min > h_max) and s_min <= S <= s_max and v_min <= V <= v_max
//   params:  h_min, h_max (OpenCV hue, 0..179), s_min, s_max, v_min, v_max (0..255)
//
//   {"id": "skin", "type": "extract.colour", "params": {"h_min": 170, "h_max": 20}}
//
// One fused pass over the BGR pixels: HSV is computed in registers (bit-exact with
// cv::cvtColor BGR2HSV) and thresholded, no HSV image is written.
#pragma once

#include <opencv2/core.hpp>

#include "nodes/mat_pool.hpp"
#include "runtime/node.hpp"

namespace mxr {

struct HsvRange {
  int h_min = 0, h_max = 179;  // inclusive; h_min > h_max wraps around 180 -> 0
  int s_min = 0, s_max = 255;
  int v_min = 0, v_max = 255;
};

// mask = 255 where the pixel's HSV lies in `range`, else 0. `bgr` is CV_8UC3; `mask` is
// (re)created as CV_8UC1 of the same size. Same result as cvtColor + inRange.
void colour_extract(const cv::Mat& bgr, const HsvRange& range, cv::Mat& mask);

class ColourExtractor : public NodeBase<ColourExtractor> {
 public:
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr Out<cv::Mat> kMask{0, "mask"};
  static inline const Param<int> kHMin{"h_min"}, kHMax{"h_max"}, kSMin{"s_min"}, kSMax{"s_max"},
      kVMin{"v_min"}, kVMax{"v_max"};
  static NodeSpec spec();
  // The HSV range as a node's validated params give it.
  static HsvRange range(const Params& params);

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  HsvRange range_;
  MatPool pool_;
};

}  // namespace mxr
