// mask.and, mask.or, mask.not: combine masks; mask.in_range: disparity band -> mask
// (thesis 5.4 step 2: keep what lies at the hand's distance).
//
//   mask.and / mask.or   inputs a, b (mask, same size) -> mask
//   mask.not             input mask -> mask
//   mask.in_range        input disparity (CV_32FC1) -> mask, 255 where min <= d <= max;
//                        NaN (invalid) is never in range. params: min, max (pixels)
//
//   {"id": "near", "type": "mask.in_range", "params": {"min": 40, "max": 64}}
#pragma once

#include <opencv2/core.hpp>

#include "nodes/mat_pool.hpp"
#include "runtime/node.hpp"

namespace mxr {

// mask = 255 where min <= disparity <= max (NaN excluded). `disparity` is CV_32FC1.
void mask_in_range(const cv::Mat& disparity, float min, float max, cv::Mat& mask);

enum class MaskLogic { And, Or };

template <MaskLogic Op>
class MaskCombine : public Node {
 public:
  static constexpr In<cv::Mat> kA{0, "a"};
  static constexpr In<cv::Mat> kB{1, "b"};
  static constexpr Out<cv::Mat> kOut{0, "mask"};
  static NodeSpec spec();
  void process(Context& ctx) override;

 private:
  MatPool pool_;
};

using MaskAnd = MaskCombine<MaskLogic::And>;
using MaskOr = MaskCombine<MaskLogic::Or>;

class MaskNot : public Node {
 public:
  static constexpr In<cv::Mat> kIn{0, "mask"};
  static constexpr Out<cv::Mat> kOut{0, "mask"};
  static NodeSpec spec();
  void process(Context& ctx) override;

 private:
  MatPool pool_;
};

class MaskInRange : public NodeBase<MaskInRange> {
 public:
  static constexpr In<cv::Mat> kDisparity{0, "disparity"};
  static constexpr Out<cv::Mat> kOut{0, "mask"};
  static inline const Param<double> kMin{"min"}, kMax{"max"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  float min_ = 0, max_ = 0;
  MatPool pool_;
};

}  // namespace mxr
