#include "nodes/extract/shadow.hpp"

#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <string>

#include "nodes/extract/hsv.hpp"
#include "nodes/types.hpp"

namespace mxr {

namespace {

struct Thresholds {
  float alpha, beta;
  int tau_h, tau_s;
};

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void shadow_row(const std::uint8_t* px, const std::uint8_t* bg, const std::uint8_t* in,
                std::uint8_t* object, std::uint8_t* shadow, int n, const Thresholds& t) {
  const float alpha = t.alpha, beta = t.beta;
  const int tau_h = t.tau_h, tau_s = t.tau_s;
  for (int i = 0; i < n; ++i) {
    const int b = px[3 * i], g = px[3 * i + 1], r = px[3 * i + 2];
    const int v = b > g ? (b > r ? b : r) : (g > r ? g : r);
    const int vmin = b < g ? (b < r ? b : r) : (g < r ? g : r);
    const int diff = v - vmin;
    const int s = (diff * hsv::kSatDiv[v] + (1 << (hsv::kShift - 1))) >> hsv::kShift;
    const int sector = v == r ? g - b : v == g ? b - r + 2 * diff : r - g + 4 * diff;
    int h = (sector * hsv::kHueDiv[diff] + (1 << (hsv::kShift - 1))) >> hsv::kShift;
    h += h < 0 ? 180 : 0;

    const int hb = bg[3 * i], sb = bg[3 * i + 1], vb = bg[3 * i + 2];
    int dh = h > hb ? h - hb : hb - h;
    dh = dh > 90 ? 180 - dh : dh;  // hue is an angle
    const float vf = static_cast<float>(v), vbf = static_cast<float>(vb);
    // `&`, not `&&`: every test always runs, so the loop vectorises.
    const bool foreground = in[i] != 0;
    const bool is_shadow = foreground & (vf >= alpha * vbf) & (vf <= beta * vbf) &
                           (dh <= tau_h) & (s - sb <= tau_s);
    shadow[i] = is_shadow ? 255 : 0;
    object[i] = foreground & !is_shadow ? 255 : 0;
  }
}

}  // namespace

void shadow_suppress_hsv(const cv::Mat& image, const cv::Mat& background_hsv,
                         const cv::Mat& mask, const ShadowParams& params, cv::Mat& object,
                         cv::Mat& shadow) {
  if (image.type() != CV_8UC3)
    throw Error("shadow suppressor needs an 8-bit BGR image (CV_8UC3), got " + describe(image));
  if (background_hsv.type() != CV_8UC3 || background_hsv.size() != image.size())
    throw Error("background is " + describe(background_hsv) + ", image is " +
                describe(image) + " (want the same size, CV_8UC3)");
  if (mask.type() != CV_8UC1 || mask.size() != image.size())
    throw Error("mask is " + describe(mask) + ", image is " + describe(image) +
                " (want the same size, CV_8UC1)");
  object.create(image.size(), CV_8UC1);
  shadow.create(image.size(), CV_8UC1);
  const Thresholds t{static_cast<float>(params.alpha), static_cast<float>(params.beta),
                     params.tau_h, params.tau_s};
  for (int y = 0; y < image.rows; ++y)
    shadow_row(image.ptr<std::uint8_t>(y), background_hsv.ptr<std::uint8_t>(y),
               mask.ptr<std::uint8_t>(y), object.ptr<std::uint8_t>(y),
               shadow.ptr<std::uint8_t>(y), image.cols, t);
}

void shadow_suppress(const cv::Mat& image, const cv::Mat& background, const cv::Mat& mask,
                     const ShadowParams& params, cv::Mat& object, cv::Mat& shadow) {
  if (background.type() != CV_8UC3)
    throw Error("background must be 8-bit BGR (CV_8UC3), got " + describe(background));
  cv::Mat background_hsv;
  cv::cvtColor(background, background_hsv, cv::COLOR_BGR2HSV);
  shadow_suppress_hsv(image, background_hsv, mask, params, object, shadow);
}

NodeSpec ShadowSuppressor::spec() {
  return NodeSpec("extract.shadow",
                  "ShadowSuppressor: removes cast shadows from a foreground mask (thesis 4.2.2.1)")
      .input(kImage, "image.bgr8", "current frame")
      .latest_input(kBackground, "image.bgr8", "background image; the newest one is used")
      .input(kMask, "mask", "foreground mask of the frame")
      .output(kObject, "mask", "foreground without shadow pixels")
      .output(kShadow, "mask", "the shadow pixels")
      .param(kAlpha, 0.4, "lowest V_I / V_B of a shadow (stronger light: lower)")
      .range(0, 1)
      .param(kBeta, 0.9, "highest V_I / V_B of a shadow (keeps noise out)")
      .range(0, 1)
      .param(kTauH, 30, "largest hue change of a shadow (0..179 scale)")
      .range(0, 90)
      .param(kTauS, 40, "largest saturation increase of a shadow")
      .range(-255, 255)
      .rule(kBeta, "alpha <= beta (else no pixel could be shadow)", [](const Params& p) { return ordered(p, kAlpha, kBeta); });
}

ShadowParams ShadowSuppressor::options(const Params& params) {
  return {params.get(kAlpha), params.get(kBeta), params.get(kTauH), params.get(kTauS)};
}

void ShadowSuppressor::open(const Params& params, OpenContext&) { params_ = options(params); }

void ShadowSuppressor::process(Context& ctx) {
  const cv::Mat& image = ctx.in(kImage);
  const cv::Mat& mask = ctx.in(kMask);
  const cv::Mat* background = ctx.get(kBackground);
  if (background == nullptr) {
    // No model yet (the extractor is still learning it): nothing can be called shadow.
    cv::Mat shadow = shadow_pool_.acquire(mask.size(), CV_8UC1);
    shadow.setTo(0);
    ctx.emit(kObject, mask);
    ctx.emit(kShadow, std::move(shadow));
    return;
  }
  if (background->data != background_.data || background->size() != background_.size()) {
    if (background->type() != CV_8UC3)
      throw Error("background must be 8-bit BGR (CV_8UC3), got " + describe(*background));
    background_ = *background;
    cv::cvtColor(background_, background_hsv_, cv::COLOR_BGR2HSV);
  }
  cv::Mat object = object_pool_.acquire(image.size(), CV_8UC1);
  cv::Mat shadow = shadow_pool_.acquire(image.size(), CV_8UC1);
  shadow_suppress_hsv(image, background_hsv_, mask, params_, object, shadow);
  ctx.emit(kObject, std::move(object));
  ctx.emit(kShadow, std::move(shadow));
}

}  // namespace mxr
