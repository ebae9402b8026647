#include "tests/marker/synth.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/marker/apriltag_detector.hpp"

namespace mxr::marker::synth {

namespace {
constexpr int kSuper = 8;
}

TagPlacement apriltag(int id, double size, const cv::Matx33d& rotation, const cv::Vec3d& translation,
                      const std::string& family) {
  TagPlacement t;
  t.image = apriltag_image(family, id, &t.black_lo, &t.black_hi);
  t.size = size;
  t.rotation = rotation;
  t.translation = translation;
  return t;
}

TagPlacement aruco(int id, double size, const cv::Matx33d& rotation, const cv::Vec3d& translation,
                   int dictionary) {
  cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(dictionary);
  int modules = dict->markerSize + 2;  // data bits + black border
  cv::Mat marker;
  cv::aruco::drawMarker(dict, id, modules, marker, 1);
  TagPlacement t;
  cv::copyMakeBorder(marker, t.image, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  t.black_lo = 1;
  t.black_hi = 1 + modules;
  t.size = size;
  t.rotation = rotation;
  t.translation = translation;
  return t;
}

void draw(cv::Mat& image, const TagPlacement& tag, const CameraModel& camera) {
  // Tag image pixel-edge coordinates (u, v) -> marker plane (X, Y) -> OpenCV pixels.
  double scale = tag.size / (tag.black_hi - tag.black_lo);
  double mid = (tag.black_lo + tag.black_hi) / 2;
  cv::Matx33d plane(scale, 0, -mid * scale, 0, scale, -mid * scale, 0, 0, 1);
  const cv::Matx33d& r = tag.rotation;
  cv::Matx33d rt(r(0, 0), r(0, 1), tag.translation[0], r(1, 0), r(1, 1), tag.translation[1],
                 r(2, 0), r(2, 1), tag.translation[2]);
  // Tag pixel centres sit at index + 0.5 in pixel-edge units.
  cv::Matx33d from_index(1, 0, 0.5, 0, 1, 0.5, 0, 0, 1);
  cv::Matx33d h = camera.K * rt * plane * from_index;

  // Bounding box of the tag image in the camera image.
  std::vector<cv::Point2d> outline{{-0.5, -0.5},
                                   {tag.image.cols - 0.5, -0.5},
                                   {tag.image.cols - 0.5, tag.image.rows - 0.5},
                                   {-0.5, tag.image.rows - 0.5}},
      projected;
  cv::perspectiveTransform(outline, projected, cv::Mat(h));
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const auto& p : projected) {
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  cv::Rect roi(cv::Point(int(std::floor(x0)) - 1, int(std::floor(y0)) - 1),
               cv::Point(int(std::ceil(x1)) + 2, int(std::ceil(y1)) + 2));
  roi &= cv::Rect(0, 0, image.cols, image.rows);
  if (roi.empty()) return;

  // Supersampled ROI: low-res pixel x covers high-res indices [S x, S x + S), so
  // X_hi = S (x - roi.x + 0.5) - 0.5.
  cv::Matx33d to_hi(kSuper, 0, kSuper * (0.5 - roi.x) - 0.5, 0, kSuper, kSuper * (0.5 - roi.y) - 0.5,
                    0, 0, 1);
  cv::Mat hi;
  cv::resize(image(roi), hi, cv::Size(), kSuper, kSuper, cv::INTER_NEAREST);
  cv::warpPerspective(tag.image, hi, cv::Mat(to_hi * h), hi.size(), cv::INTER_NEAREST,
                      cv::BORDER_TRANSPARENT);
  cv::Mat lo;
  cv::resize(hi, lo, roi.size(), 0, 0, cv::INTER_AREA);
  lo.copyTo(image(roi));
}

void degrade(cv::Mat& image, double blur_sigma, double noise_sigma, std::uint64_t seed) {
  if (blur_sigma > 0) cv::GaussianBlur(image, image, cv::Size(), blur_sigma);
  if (noise_sigma > 0) {
    cv::Mat noise(image.size(), CV_32F), f;
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0, noise_sigma);
    image.convertTo(f, CV_32F);
    f += noise;
    f.convertTo(image, CV_8U);  // saturating
  }
}

cv::Matx33d rotation_deg(double roll, double pitch, double yaw) {
  double a = roll * CV_PI / 180, b = pitch * CV_PI / 180, c = yaw * CV_PI / 180;
  cv::Matx33d rx(1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a));
  cv::Matx33d ry(std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b));
  cv::Matx33d rz(std::cos(c), -std::sin(c), 0, std::sin(c), std::cos(c), 0, 0, 0, 1);
  return rz * ry * rx;
}

double rotation_error_deg(const cv::Matx33d& r_est, const cv::Matx33d& r_true) {
  cv::Matx33d d = r_est.t() * r_true;
  double c = std::clamp((cv::trace(d) - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / CV_PI;
}

}  // namespace mxr::marker::synth
