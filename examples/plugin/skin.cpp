#include "skin.hpp"

#include <opencv2/imgproc.hpp>
#include <string>

namespace mxr_skin {

void skin_mask(const cv::Mat& bgr, const ChromaRange& range, cv::Mat& ycrcb, cv::Mat& mask) {
  if (bgr.type() != CV_8UC3)
    throw mxr::Error("skin classifier needs an 8-bit BGR image (CV_8UC3), got " + std::to_string(bgr.channels()) +
                     " channel(s) of depth " + std::to_string(bgr.depth()));
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::inRange(ycrcb, cv::Scalar(0, range.cr_min, range.cb_min), cv::Scalar(255, range.cr_max, range.cb_max), mask);
}

mxr::NodeSpec SkinClassifier::spec() {
  return mxr::NodeSpec("skin.ycrcb", "Skin pixels by their chroma in YCrCb (Chai and Ngan 1999)")
      .input(kImage, "image.bgr8", "image to classify")
      .output(kMask, "mask", "255 where the pixel's colour is a skin tone")
      .param(kCrMin, 133, "lowest Cr (red-difference chroma) kept")
      .range(0, 255)
      .param(kCrMax, 173, "highest Cr kept")
      .range(0, 255)
      .param(kCbMin, 77, "lowest Cb (blue-difference chroma) kept")
      .range(0, 255)
      .param(kCbMax, 127, "highest Cb kept")
      .range(0, 255)
      .rule(kCrMax, "cr_min <= cr_max", [](const mxr::Params& p) { return mxr::ordered(p, kCrMin, kCrMax); })
      .rule(kCbMax, "cb_min <= cb_max", [](const mxr::Params& p) { return mxr::ordered(p, kCbMin, kCbMax); });
}

void SkinClassifier::open(const mxr::Params& params, mxr::OpenContext&) {
  range_ = {params.get(kCrMin), params.get(kCrMax), params.get(kCbMin), params.get(kCbMax)};
}

void SkinClassifier::process(mxr::Context& ctx) {
  const cv::Mat& image = ctx.in(kImage);
  cv::Mat mask = pool_.acquire(image.size(), CV_8UC1);
  skin_mask(image, range_, ycrcb_, mask);
  ctx.emit(kMask, std::move(mask));
}

}  // namespace mxr_skin
