#include "nodes/extract/colour.hpp"

#include <cstdint>
#include <string>

#include "nodes/extract/hsv.hpp"

namespace mxr {

namespace {

struct RowThresholds {
  int h_min, h_span;  // hue in range <=> (h - h_min) mod 180 <= h_span
  int s_min, s_max, v_min, v_max;
};

// Written so the compiler vectorises it: no branches, the reciprocal tables become
// gathers. Cloned for AVX-512 / AVX2 with the baseline as fallback (picked at load time).
__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void colour_row(const std::uint8_t* px, std::uint8_t* out, int n, const RowThresholds& t) {
  const int h_min = t.h_min, h_span = t.h_span;
  const int s_min = t.s_min, s_max = t.s_max, v_min = t.v_min, v_max = t.v_max;
  for (int i = 0; i < n; ++i) {
    const int b = px[3 * i], g = px[3 * i + 1], r = px[3 * i + 2];
    const int v = b > g ? (b > r ? b : r) : (g > r ? g : r);
    const int vmin = b < g ? (b < r ? b : r) : (g < r ? g : r);
    const int diff = v - vmin;
    const int s = (diff * hsv::kSatDiv[v] + (1 << (hsv::kShift - 1))) >> hsv::kShift;
    const int sector = v == r ? g - b : v == g ? b - r + 2 * diff : r - g + 4 * diff;
    // Before OpenCV's "+180 if negative", h is in -30..150; the offset test absorbs it.
    const int h = (sector * hsv::kHueDiv[diff] + (1 << (hsv::kShift - 1))) >> hsv::kShift;
    int d = h - h_min;
    d += d < 0 ? 180 : 0;
    d += d < 0 ? 180 : 0;
    const bool inside = d <= h_span && s >= s_min && s <= s_max && v >= v_min && v <= v_max;
    out[i] = inside ? 255 : 0;
  }
}

}  // namespace

void colour_extract(const cv::Mat& bgr, const HsvRange& range, cv::Mat& mask) {
  if (bgr.type() != CV_8UC3)
    throw Error("colour extractor needs an 8-bit BGR image (CV_8UC3), got type " +
                std::to_string(bgr.type()) + " with " + std::to_string(bgr.channels()) +
                " channels");
  mask.create(bgr.size(), CV_8UC1);
  const RowThresholds t{range.h_min, (range.h_max - range.h_min + 180) % 180,
                        range.s_min, range.s_max, range.v_min, range.v_max};
  if (bgr.isContinuous() && mask.isContinuous()) {
    colour_row(bgr.ptr<std::uint8_t>(), mask.ptr<std::uint8_t>(),
               static_cast<int>(bgr.total()), t);
    return;
  }
  for (int y = 0; y < bgr.rows; ++y)
    colour_row(bgr.ptr<std::uint8_t>(y), mask.ptr<std::uint8_t>(y), bgr.cols, t);
}

NodeSpec ColourExtractor::spec() {
  return NodeSpec("extract.colour",
                  "ColourExtractor: mask of pixels whose HSV lies in a range (thesis 4.2.2)")
      .input(kImage, "image.bgr8", "image to classify")
      .output(kMask, "mask", "255 where the pixel's colour is in range")
      .param(kHMin, 0, "lowest hue kept; above h_max wraps through red")
      .range(0, 179)
      .param(kHMax, 179, "highest hue kept")
      .range(0, 179)
      .param(kSMin, 0, "lowest saturation kept")
      .range(0, 255)
      .param(kSMax, 255, "highest saturation kept")
      .range(0, 255)
      .param(kVMin, 0, "lowest value (brightness) kept")
      .range(0, 255)
      .param(kVMax, 255, "highest value (brightness) kept")
      .range(0, 255)
      .rule(kSMax, "s_min <= s_max", [](const Params& p) { return ordered(p, kSMin, kSMax); })
      .rule(kVMax, "v_min <= v_max", [](const Params& p) { return ordered(p, kVMin, kVMax); });
}

HsvRange ColourExtractor::range(const Params& params) {
  return {params.get(kHMin), params.get(kHMax), params.get(kSMin),
          params.get(kSMax), params.get(kVMin), params.get(kVMax)};
}

void ColourExtractor::open(const Params& params, OpenContext&) { range_ = range(params); }

void ColourExtractor::process(Context& ctx) {
  const cv::Mat& image = ctx.in(kImage);
  cv::Mat mask = pool_.acquire(image.size(), CV_8UC1);
  colour_extract(image, range_, mask);
  ctx.emit(kMask, std::move(mask));
}

}  // namespace mxr
