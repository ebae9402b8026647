// Synthetic rectified stereo pairs with exact disparity: a random texture (a sum of
// random sinusoids, so it can be sampled anywhere without interpolation error) seen by
// two cameras, with the scene given as the disparity of each left pixel.
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

namespace mxr::test {

class Texture {
 public:
  explicit Texture(unsigned seed, int waves = 24) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> freq(0.15, 1.4), phase(0, 2 * M_PI), dir(0, M_PI);
    for (int i = 0; i < waves; ++i) {
      const double f = freq(rng), a = dir(rng);
      waves_.push_back({f * std::cos(a), f * std::sin(a), phase(rng)});
    }
  }
  // Grey value in 0..255 at a real position.
  double operator()(double u, double v) const {
    double s = 0;
    for (const Wave& w : waves_) s += std::sin(w.fx * u + w.fy * v + w.phase);
    return std::clamp(128 + 95 * s / std::sqrt(0.5 * waves_.size()), 0.0, 255.0);
  }

 private:
  struct Wave {
    double fx, fy, phase;
  };
  std::vector<Wave> waves_;
};

struct StereoPair {
  cv::Mat left, right;  // CV_8UC1
  cv::Mat disparity;    // CV_32FC1: true disparity of every left pixel
  cv::Mat occluded;     // CV_8UC1: 255 where the left pixel is hidden in the right view
};

// A scene of surfaces: for a left pixel (x, y), `layer(x, y)` says which surface it sees
// (larger = nearer) and `disp(layer, x, y)` that surface's disparity there. Surfaces are
// painted with the same texture, at the position they have in the left view, so a surface
// point seen at left x is seen at right x - d.
inline StereoPair render(cv::Size size, const Texture& tex,
                         const std::function<int(double, double)>& layer,
                         const std::function<double(int, double, double)>& disp) {
  StereoPair p;
  p.left.create(size, CV_8UC1);
  p.right.create(size, CV_8UC1);
  p.disparity.create(size, CV_32FC1);
  p.occluded = cv::Mat::zeros(size, CV_8UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const int l = layer(x, y);
      p.left.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(tex(x + 1000 * l, y));
      p.disparity.at<float>(y, x) = static_cast<float>(disp(l, x, y));
    }
  // Right pixel xr sees the nearest surface whose left position xl has xl - d(xl) = xr.
  // Every surface here has |dd/dx| < 1, so each surface's xl is found by fixed-point
  // iteration; surfaces are tried nearest first and must cover xl in the left's layer map.
  const int layers = 3;
  for (int y = 0; y < size.height; ++y)
    for (int xr = 0; xr < size.width; ++xr) {
      double value = tex(xr + 5000, y);  // seen only by the right camera
      for (int l = layers - 1; l >= 0; --l) {
        double xl = xr + disp(l, xr, y);
        for (int it = 0; it < 50; ++it) xl = xr + disp(l, xl, y);
        if (xl < -0.5 || xl > size.width - 0.5) continue;
        if (layer(xl, y) != l) continue;
        value = tex(xl + 1000 * l, y);
        break;
      }
      p.right.at<std::uint8_t>(y, xr) = cv::saturate_cast<std::uint8_t>(value);
    }
  // Occluded: the surface point of left pixel x is not what the right camera sees at x - d.
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const int l = layer(x, y);
      const double xr = x - disp(l, x, y);
      for (int n = layers - 1; n > l; --n) {
        double xl = xr + disp(n, xr, y);
        for (int it = 0; it < 50; ++it) xl = xr + disp(n, xl, y);
        if (xl >= -0.5 && xl <= size.width - 0.5 && layer(xl, y) == n) {
          p.occluded.at<std::uint8_t>(y, x) = 255;
          break;
        }
      }
    }
  return p;
}

// Background plane at disparity `bg`, a foreground rectangle at `fg`.
inline StereoPair planes_with_patch(cv::Size size, double bg, double fg, cv::Rect patch,
                                    unsigned seed = 1) {
  Texture tex(seed);
  return render(
      size, tex,
      [patch](double x, double y) {
        const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
        return patch.contains({xi, yi}) ? 1 : 0;
      },
      [bg, fg](int l, double, double) { return l == 1 ? fg : bg; });
}

// One slanted plane: d = d0 + ax * x + ay * y.
inline StereoPair slanted_plane(cv::Size size, double d0, double ax, double ay, unsigned seed = 2) {
  Texture tex(seed);
  return render(
      size, tex, [](double, double) { return 0; },
      [d0, ax, ay](int, double x, double y) { return d0 + ax * x + ay * y; });
}

// 255 where a float map holds a number, 0 where NaN.
inline cv::Mat valid(const cv::Mat& m) {
  cv::Mat out(m.size(), CV_8UC1);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) out.at<std::uint8_t>(y, x) = std::isnan(m.at<float>(y, x)) ? 0 : 255;
  return out;
}

// Share of the pixels in `where` (8-bit mask) whose estimate is within `tol` of the truth
// (NaN counts as wrong), and the mean absolute error of the valid ones.
struct Agreement {
  double within = 0, mean_abs_error = 0;
  int pixels = 0, valid = 0;
};
inline Agreement agreement(const cv::Mat& est, const cv::Mat& truth, const cv::Mat& where,
                           double tol) {
  Agreement a;
  int good = 0;
  double err = 0;
  for (int y = 0; y < est.rows; ++y)
    for (int x = 0; x < est.cols; ++x) {
      if (!where.at<std::uint8_t>(y, x)) continue;
      ++a.pixels;
      const float e = est.at<float>(y, x);
      if (std::isnan(e)) continue;
      ++a.valid;
      const double d = std::abs(e - truth.at<float>(y, x));
      err += d;
      if (d <= tol) ++good;
    }
  a.within = a.pixels ? double(good) / a.pixels : 0;
  a.mean_abs_error = a.valid ? err / a.valid : 0;
  return a;
}

}  // namespace mxr::test
