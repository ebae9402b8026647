#include "nodes/morph/morph.hpp"

#include <opencv2/imgproc.hpp>

namespace mxr {

namespace {

struct OpInfo {
  const char* type;
  const char* doc;
  int cv_op;
};

constexpr OpInfo info(MorphOp op) {
  switch (op) {
    case MorphOp::Erode:
      return {"morph.erode", "Erosion: removes isolated foreground pixels (thesis 4.2.3)",
              cv::MORPH_ERODE};
    case MorphOp::Dilate:
      return {"morph.dilate", "Dilation: fills holes in foreground objects (thesis 4.2.3)",
              cv::MORPH_DILATE};
    case MorphOp::Open:
      return {"morph.open", "Opening: erosion then dilation (thesis 4.2.3)", cv::MORPH_OPEN};
    case MorphOp::Close:
      return {"morph.close", "Closing: dilation then erosion", cv::MORPH_CLOSE};
  }
  return {"", "", 0};
}

}  // namespace

cv::Mat structuring_element(ElementShape shape, int size) {
  const int cv_shape = shape == ElementShape::Ellipse ? cv::MORPH_ELLIPSE
                       : shape == ElementShape::Cross ? cv::MORPH_CROSS
                                                      : cv::MORPH_RECT;
  if (size < 1) throw Error("structuring element size must be >= 1, got " + std::to_string(size));
  return cv::getStructuringElement(cv_shape, cv::Size(size, size));
}

void morph(const cv::Mat& mask, MorphOp op, const cv::Mat& kernel, int iterations,
           cv::Mat& out) {
  if (mask.type() != CV_8UC1)
    throw Error("morphology needs an 8-bit single-channel mask, got type " +
                std::to_string(mask.type()));
  cv::morphologyEx(mask, out, info(op).cv_op, kernel, cv::Point(-1, -1), iterations);
}

template <MorphOp Op>
NodeSpec Morphology<Op>::spec() {
  return NodeSpec(info(Op).type, info(Op).doc)
      .input(kIn, "mask", "mask to condition")
      .output(kOut, "mask", "conditioned mask")
      .param(kShape, ElementShape::Rect, "structuring element shape")
      .param(kSize, 3, "structuring element edge")
      .range(1, 99)
      .unit("px")
      .check([](const json& v) {
        return v.get<int>() % 2 == 1
                   ? std::string()
                   : "must be odd so the kernel is centred (got " + v.dump() + ")";
      })
      .param(kIterations, 1, "times the operation is applied")
      .range(1, 100);
}

template <MorphOp Op>
void Morphology<Op>::open(const Params& params, OpenContext&) {
  kernel_ = structuring_element(params.get(kShape), params.get(kSize));
  iterations_ = params.get(kIterations);
}

template <MorphOp Op>
void Morphology<Op>::process(Context& ctx) {
  const cv::Mat& mask = ctx.in(kIn);
  cv::Mat out = pool_.acquire(mask.size(), CV_8UC1);
  morph(mask, Op, kernel_, iterations_, out);
  ctx.emit(kOut, std::move(out));
}

template class Morphology<MorphOp::Erode>;
template class Morphology<MorphOp::Dilate>;
template class Morphology<MorphOp::Open>;
template class Morphology<MorphOp::Close>;

}  // namespace mxr
