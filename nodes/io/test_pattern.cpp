#include "nodes/io/test_pattern.hpp"

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>


namespace mxr {

cv::Point2d ball_centre(cv::Size size, std::int64_t n) {
  double t = static_cast<double>(n) / 60.0 * 2 * std::numbers::pi;
  int r = ball_radius(size);
  return {size.width / 2.0 + (size.width / 2.0 - r) * std::sin(t),
          size.height / 2.0 + (size.height / 2.0 - r) * std::sin(2 * t)};
}

int ball_radius(cv::Size size) { return std::max(2, std::min(size.width, size.height) / 10); }

void draw_test_pattern(TestPattern pattern, cv::Size size, std::int64_t n, int square, cv::Mat& out) {
  out.create(size, CV_8UC3);
  switch (pattern) {
    case TestPattern::Bars: {
      // The eight 75% EBU bars: white, yellow, cyan, green, magenta, red, blue, black (BGR).
      static const cv::Vec3b bars[8] = {{191, 191, 191}, {0, 191, 191}, {191, 191, 0}, {0, 191, 0},
                                        {191, 0, 191},   {0, 0, 191},   {191, 0, 0},   {0, 0, 0}};
      for (int y = 0; y < size.height; ++y) {
        cv::Vec3b* row = out.ptr<cv::Vec3b>(y);
        for (int x = 0; x < size.width; ++x) row[x] = bars[x * 8 / size.width];
      }
      break;
    }
    case TestPattern::Checkerboard:
      for (int y = 0; y < size.height; ++y) {
        cv::Vec3b* row = out.ptr<cv::Vec3b>(y);
        for (int x = 0; x < size.width; ++x) {
          unsigned char v = ((x / square + y / square) % 2) ? 255 : 0;
          row[x] = {v, v, v};
        }
      }
      break;
    case TestPattern::Ball:
      out.setTo(cv::Scalar(40, 40, 40));
      cv::circle(out, ball_centre(size, n), ball_radius(size), cv::Scalar(255, 255, 255), cv::FILLED,
                 cv::LINE_AA);
      break;
    case TestPattern::Noise: {
      cv::RNG rng(static_cast<std::uint64_t>(n) * 2654435761u + 1);
      rng.fill(out, cv::RNG::UNIFORM, 0, 256);
      break;
    }
  }
}

}  // namespace mxr
