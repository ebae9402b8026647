// skin.ycrcb: a skin classifier in YCrCb, the example of a node written outside mxr and
// loaded by graphrun as a plugin (libmxr_skin.so).
//
//   inputs:  image  image.bgr8
//   outputs: mask   mask, 255 where cr_min <= Cr <= cr_max and cb_min <= Cb <= cb_max
//   params:  cr_min, cr_max, cb_min, cb_max (0..255; defaults 133..173, 77..127)
//
//   {"id": "skin", "type": "skin.ycrcb", "params": {"cr_min": 140}}
//
// Skin tones of every complexion fall in one small region of the chroma plane, whatever
// their brightness, so luma is ignored: D. Chai and K. N. Ngan, "Face segmentation using
// skin-color map in videophone applications", IEEE TCSVT 9(4), 1999 (the default ranges).
#pragma once

#include <opencv2/core.hpp>

#include "nodes/mat_pool.hpp"
#include "runtime/node.hpp"

namespace mxr_skin {

struct ChromaRange {
  int cr_min = 133, cr_max = 173;  // inclusive
  int cb_min = 77, cb_max = 127;
};

// mask = 255 where the pixel's Cr and Cb lie in `range`, else 0. `bgr` is CV_8UC3;
// `ycrcb` is scratch space, `mask` is (re)created as CV_8UC1 of the same size.
void skin_mask(const cv::Mat& bgr, const ChromaRange& range, cv::Mat& ycrcb, cv::Mat& mask);

class SkinClassifier : public mxr::NodeBase<SkinClassifier> {
 public:
  static constexpr mxr::In<cv::Mat> kImage{0, "image"};
  static constexpr mxr::Out<cv::Mat> kMask{0, "mask"};
  static inline const Param<int> kCrMin{"cr_min"}, kCrMax{"cr_max"};
  static inline const Param<int> kCbMin{"cb_min"}, kCbMax{"cb_max"};
  static mxr::NodeSpec spec();

  void open(const mxr::Params& params, mxr::OpenContext& ctx) override;
  void process(mxr::Context& ctx) override;

 private:
  ChromaRange range_;
  cv::Mat ycrcb_;
  mxr::MatPool pool_;
};

}  // namespace mxr_skin
