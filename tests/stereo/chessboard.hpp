// Chessboard views rendered through a camera with known K and distortion: each pixel's
// ray (undistorted with the camera's own model) is cut with the board plane, 2x2 samples
// per pixel.
#pragma once

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <vector>

namespace mxr::test {

struct Camera {
  cv::Matx33d K;
  cv::Mat D;        // 1x5
  cv::Matx33d R;    // world (camera 1) -> this camera
  cv::Vec3d T;
};

// The board's first inner corner at the origin of its frame, x along rows, z = 0; the
// pose maps board points into camera-1 coordinates. Squares beyond the inner corners:
// one on each side, then white.
inline cv::Mat render_chessboard(const Camera& cam, const cv::Matx33d& board_R,
                                 const cv::Vec3d& board_t, cv::Size inner, double square,
                                 cv::Size image) {
  std::vector<cv::Point2f> samples;
  samples.reserve(static_cast<std::size_t>(image.area()) * 4);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (float dy : {-0.25f, 0.25f})
        for (float dx : {-0.25f, 0.25f}) samples.emplace_back(x + dx, y + dy);
  std::vector<cv::Point2f> rays;
  cv::undistortPoints(samples, rays, cv::Mat(cam.K), cam.D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 1e-10));
  // Board pose in this camera: X_cam = R (board_R b + board_t) + T.
  const cv::Matx33d Rb = cam.R * board_R;
  const cv::Vec3d tb = cam.R * board_t + cam.T;
  const cv::Vec3d n(Rb(0, 2), Rb(1, 2), Rb(2, 2));
  const double nt = n.dot(tb);
  cv::Mat out(image, CV_8UC1);
  for (int i = 0; i < image.area(); ++i) {
    double sum = 0;
    for (int s = 0; s < 4; ++s) {
      const cv::Point2f r = rays[4 * i + s];
      const cv::Vec3d ray(r.x, r.y, 1);
      const cv::Vec3d X = ray * (nt / n.dot(ray));
      const cv::Vec3d b = Rb.t() * (X - tb);
      const int sx = static_cast<int>(std::floor(b[0] / square)),
                sy = static_cast<int>(std::floor(b[1] / square));
      const bool on_board = sx >= -1 && sx < inner.width && sy >= -1 && sy < inner.height;
      sum += on_board && ((sx + sy) & 1) == 0 ? 30 : 225;
    }
    out.at<std::uint8_t>(i / image.width, i % image.width) = static_cast<std::uint8_t>(sum / 4);
  }
  return out;
}

}  // namespace mxr::test
