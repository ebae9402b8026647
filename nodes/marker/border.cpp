#include "nodes/marker/border.hpp"

#include <opencv2/imgproc.hpp>
#include <vector>

namespace mxr::marker {

bool marker_inside_image(const std::array<cv::Point2f, 4>& corners, cv::Size size, double ring,
                         double margin) {
  // Grown through the square's homography: perspective keeps the ring's true shape. The
  // grown quad is convex, so its corners inside means all of it is.
  std::vector<cv::Point2f> unit{{0, 0}, {1, 0}, {1, 1}, {0, 1}}, quad(corners.begin(), corners.end());
  cv::Mat h = cv::getPerspectiveTransform(unit, quad);
  float lo = static_cast<float>(-ring), hi = static_cast<float>(1 + ring);
  std::vector<cv::Point2f> grown{{lo, lo}, {hi, lo}, {hi, hi}, {lo, hi}}, out;
  cv::perspectiveTransform(grown, out, h);
  for (const cv::Point2f& p : out)
    if (!(p.x >= margin - 0.5 && p.y >= margin - 0.5 && p.x <= size.width - 0.5 - margin &&
          p.y <= size.height - 0.5 - margin))
      return false;
  return true;
}

}  // namespace mxr::marker
