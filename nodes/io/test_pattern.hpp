// Synthetic video in the manner of GStreamer's videotestsrc: colour bars, a checkerboard,
// a ball moving on a fixed path, and seeded noise. Frame n is a pure function of n.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace mxr {

enum class TestPattern { Bars, Checkerboard, Ball, Noise };

// Draws frame `n` into `out` (CV_8UC3, `size`), reusing its buffer when it fits.
void draw_test_pattern(TestPattern pattern, cv::Size size, std::int64_t n, int square, cv::Mat& out);

// Centre of the ball in frame n (Ball pattern): a Lissajous path inside the frame.
cv::Point2d ball_centre(cv::Size size, std::int64_t n);
int ball_radius(cv::Size size);

}  // namespace mxr
