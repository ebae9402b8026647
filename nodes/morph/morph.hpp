// morph.erode, morph.dilate, morph.open, morph.close: conditioning (thesis 4.2.3).
//
//   inputs:  mask        mask
//   outputs: mask        mask after the operation
//   params:  shape       rect, ellipse or cross structuring element
//            size        kernel edge in pixels (odd, so the kernel is centred)
//            iterations  times the operation is applied (open: erode N times, then
//                        dilate N times)
//
//   {"id": "clean", "type": "morph.open", "params": {"shape": "rect", "size": 3}}
//
// OpenCV's morphology; pixels outside the image never erode or dilate the border.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "nodes/mat_pool.hpp"
#include "runtime/node.hpp"

namespace mxr {

enum class MorphOp { Erode, Dilate, Open, Close };
enum class ElementShape { Rect, Ellipse, Cross };

// The structuring element, size x size.
cv::Mat structuring_element(ElementShape shape, int size);
// out = op(mask) with `kernel`, `iterations` times.
void morph(const cv::Mat& mask, MorphOp op, const cv::Mat& kernel, int iterations,
           cv::Mat& out);

template <MorphOp Op>
class Morphology : public NodeBase<Morphology<Op>> {
 public:
  template <class T>
  using Param = ParamHandle<Morphology<Op>, T>;
  static constexpr In<cv::Mat> kIn{0, "mask"};
  static constexpr Out<cv::Mat> kOut{0, "mask"};
  static inline const Param<ElementShape> kShape{
      "shape", {{"rect", ElementShape::Rect}, {"ellipse", ElementShape::Ellipse}, {"cross", ElementShape::Cross}}};
  static inline const Param<int> kSize{"size"}, kIterations{"iterations"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  cv::Mat kernel_;
  int iterations_ = 1;
  MatPool pool_;
};

using Erode = Morphology<MorphOp::Erode>;
using Dilate = Morphology<MorphOp::Dilate>;
using Opening = Morphology<MorphOp::Open>;
using Closing = Morphology<MorphOp::Close>;

}  // namespace mxr
