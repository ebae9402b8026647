// ArUco's square search and decoding (Garrido-Jurado et al. 2014) as OpenCV 4.6 contrib's
// cv::aruco::detectMarkers does it, for its non-inverted, non-Aruco3 path with no corner
// refinement or with cornerSubPix: the same ids and corners, to the bit, in the same order
// (test_aruco_search compares the two). It is faster in two ways:
// - the adaptive threshold of every window size is read off one integral image, where
//   detectMarkers box-filters the image again for each size (3, 13 and 23 by default);
// - its frame-sized images (padded copy, integral, thresholds) and contour lists live from
//   frame to frame instead of being allocated per call.
#pragma once

#include <opencv2/aruco.hpp>
#include <vector>

namespace mxr::marker {

// Box sums of an image for mean thresholds: the integral image of the image with `pad`
// pixels replicated round it (cv::BORDER_REPLICATE, as cv::adaptiveThreshold pads).
struct BoxSums {
  cv::Mat padded;
  // CV_32S, (rows + 2 pad + 1) x (cols + 2 pad + 1). Past 8 Mpx of bright pixels the sums
  // wrap modulo 2^32 (cv::integral wraps), and a window's sum, a difference, is still exact.
  cv::Mat sums;
  int pad = 0;

  // Ready for windows up to `max_window` (odd) px.
  void compute(const cv::Mat& gray, int max_window);
};

// cv::adaptiveThreshold(gray, out, 255, ADAPTIVE_THRESH_MEAN_C, THRESH_BINARY_INV, window,
// constant), to the bit: 255 where the pixel is at least floor(constant) below its window's
// mean (rounded to an integer, as the box filter rounds it). `sums` is `gray`'s, with
// `window` (odd) at most the one it was computed for; window and constant small enough
// (as detectMarkers' are) for the comparison to stay below 2^24, which it checks.
void mean_threshold_inv(const cv::Mat& gray, const BoxSums& sums, int window, double constant,
                        cv::Mat& out);

class ArucoSearch {
 public:
  // Throws mxr::Error for parameters it does not follow detectMarkers in: inverted markers,
  // Aruco3, and the contour and AprilTag corner refinements.
  ArucoSearch(cv::Ptr<cv::aruco::Dictionary> dictionary,
              cv::Ptr<cv::aruco::DetectorParameters> params);

  // detectMarkers(gray, dictionary, corners, ids, params) for a CV_8UC1 image.
  void detect(const cv::Mat& gray, std::vector<std::vector<cv::Point2f>>& corners,
              std::vector<int>& ids);

 private:
  struct Scale {  // one threshold window's image and the squares found in it
    cv::Mat binary;
    std::vector<std::vector<cv::Point>> contours;
    std::vector<std::vector<cv::Point2f>> squares;
    std::vector<int> perimeters;  // the squares' contour lengths, px
  };

  void find_squares(Scale& scale) const;
  std::vector<int> keep_apart(const std::vector<std::vector<cv::Point2f>>& squares,
                              const std::vector<int>& perimeters) const;
  int identify(const cv::Mat& gray, const std::vector<cv::Point2f>& square,
               int& rotation) const;

  cv::Ptr<cv::aruco::Dictionary> dictionary_;
  cv::Ptr<cv::aruco::DetectorParameters> params_;
  std::vector<int> windows_;
  BoxSums sums_;
  std::vector<Scale> scales_;
};

}  // namespace mxr::marker
