#include "nodes/mask/mask_ops.hpp"

#include <cstdint>
#include <string>

namespace mxr {

namespace {

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void in_range_row(const float* d, std::uint8_t* out, int n, float min, float max) {
  // `&`, not `&&`: both compares always run, so the loop vectorises. NaN compares false.
  for (int i = 0; i < n; ++i) out[i] = (d[i] >= min) & (d[i] <= max) ? 255 : 0;
}

void check_mask(const cv::Mat& m, const char* port) {
  if (m.type() != CV_8UC1)
    throw Error(std::string("input '") + port + "' must be an 8-bit mask (CV_8UC1), got type " +
                std::to_string(m.type()));
}

}  // namespace

void mask_in_range(const cv::Mat& disparity, float min, float max, cv::Mat& mask) {
  if (disparity.type() != CV_32FC1)
    throw Error("disparity must be float pixels (CV_32FC1), got type " +
                std::to_string(disparity.type()));
  mask.create(disparity.size(), CV_8UC1);
  for (int y = 0; y < disparity.rows; ++y)
    in_range_row(disparity.ptr<float>(y), mask.ptr<std::uint8_t>(y), disparity.cols, min, max);
}

template <MaskLogic Op>
NodeSpec MaskCombine<Op>::spec() {
  const bool is_and = Op == MaskLogic::And;
  return NodeSpec(is_and ? "mask.and" : "mask.or",
                  is_and ? "Pixels set in both masks" : "Pixels set in either mask")
      .input(kA, "mask", "first mask")
      .input(kB, "mask", "second mask, same size")
      .output(kOut, "mask", is_and ? "a AND b" : "a OR b");
}

template <MaskLogic Op>
void MaskCombine<Op>::process(Context& ctx) {
  const cv::Mat& a = ctx.in(kA);
  const cv::Mat& b = ctx.in(kB);
  check_mask(a, kA.name);
  check_mask(b, kB.name);
  if (a.size() != b.size())
    throw Error("masks differ in size: a is " + std::to_string(a.cols) + "x" +
                std::to_string(a.rows) + ", b is " + std::to_string(b.cols) + "x" +
                std::to_string(b.rows));
  cv::Mat out = pool_.acquire(a.size(), CV_8UC1);
  if constexpr (Op == MaskLogic::And)
    cv::bitwise_and(a, b, out);
  else
    cv::bitwise_or(a, b, out);
  ctx.emit(kOut, std::move(out));
}

template class MaskCombine<MaskLogic::And>;
template class MaskCombine<MaskLogic::Or>;

NodeSpec MaskNot::spec() {
  return NodeSpec("mask.not", "Inverts a mask")
      .input(kIn, "mask", "mask to invert")
      .output(kOut, "mask", "inverted mask");
}

void MaskNot::process(Context& ctx) {
  const cv::Mat& in = ctx.in(kIn);
  check_mask(in, kIn.name);
  cv::Mat out = pool_.acquire(in.size(), CV_8UC1);
  cv::bitwise_not(in, out);
  ctx.emit(kOut, std::move(out));
}

NodeSpec MaskInRange::spec() {
  return NodeSpec("mask.in_range", "Mask of pixels whose disparity lies in [min, max]")
      .input(kDisparity, "disparity", "disparity in pixels, NaN = invalid")
      .output(kOut, "mask", "255 where min <= disparity <= max")
      .param(kMin, 0.0, "smallest disparity kept")
      .unit("px")
      .param(kMax, 1e9, "largest disparity kept")
      .unit("px")
      .rule(kMax, "min <= max (else the mask is always empty)", [](const Params& p) { return ordered(p, kMin, kMax); });
}

void MaskInRange::open(const Params& params, OpenContext&) {
  min_ = static_cast<float>(params.get(kMin));
  max_ = static_cast<float>(params.get(kMax));
}

void MaskInRange::process(Context& ctx) {
  const cv::Mat& disparity = ctx.in(kDisparity);
  cv::Mat out = pool_.acquire(disparity.size(), CV_8UC1);
  mask_in_range(disparity, min_, max_, out);
  ctx.emit(kOut, std::move(out));
}

}  // namespace mxr
