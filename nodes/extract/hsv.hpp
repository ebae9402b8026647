// HSV of 8-bit BGR pixels, bit-exact with cv::cvtColor(COLOR_BGR2HSV): H in 0..179,
// S and V in 0..255. OpenCV's fixed-point formula (12-bit reciprocal tables), written
// here so extractors can fuse it with their thresholds instead of writing an HSV image.
#pragma once

#include <array>
#include <cstdint>

namespace mxr::hsv {

constexpr int kShift = 12;

// round((255 << 12) / v) and round((180 << 12) / (6 diff)), as OpenCV's sdiv/hdiv tables.
inline constexpr std::array<int, 256> kSatDiv = [] {
  std::array<int, 256> t{};
  for (int i = 1; i < 256; ++i) t[i] = ((255 << kShift) * 2 + i) / (2 * i);
  return t;
}();
inline constexpr std::array<int, 256> kHueDiv = [] {
  std::array<int, 256> t{};
  for (int i = 1; i < 256; ++i) t[i] = ((180 << kShift) * 2 + 6 * i) / (12 * i);
  return t;
}();

struct Pixel {
  int h, s, v;
};

inline Pixel from_bgr(int b, int g, int r) {
  const int v = b > g ? (b > r ? b : r) : (g > r ? g : r);
  const int vmin = b < g ? (b < r ? b : r) : (g < r ? g : r);
  const int diff = v - vmin;
  const int s = (diff * kSatDiv[v] + (1 << (kShift - 1))) >> kShift;
  // Sector by the channel that holds the maximum, red first as OpenCV does.
  const int n = v == r ? g - b : v == g ? b - r + 2 * diff : r - g + 4 * diff;
  int h = (n * kHueDiv[diff] + (1 << (kShift - 1))) >> kShift;
  h += h < 0 ? 180 : 0;
  return {h, s, v};
}

}  // namespace mxr::hsv
