#include "nodes/io/synthetic_stereo.hpp"

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

namespace mxr {

Rig ideal_rig(cv::Size size, double focal, double baseline) {
  Rig rig;
  rig.image_size = size;
  double cx = (size.width - 1) / 2.0, cy = (size.height - 1) / 2.0;
  rig.K1 = (cv::Mat_<double>(3, 3) << focal, 0, cx, 0, focal, cy, 0, 0, 1);
  rig.K2 = rig.K1.clone();
  rig.D1 = cv::Mat::zeros(1, 5, CV_64F);
  rig.D2 = rig.D1.clone();
  rig.R = cv::Mat::eye(3, 3, CV_64F);
  rig.T = (cv::Mat_<double>(3, 1) << -baseline, 0, 0);
  rig.R1 = rig.R.clone();
  rig.R2 = rig.R.clone();
  rig.P1 = (cv::Mat_<double>(3, 4) << focal, 0, cx, 0, 0, focal, cy, 0, 0, 0, 1, 0);
  rig.P2 = (cv::Mat_<double>(3, 4) << focal, 0, cx, -focal * baseline, 0, focal, cy, 0, 0, 0, 1, 0);
  // Q maps (x, y, d, 1) to homogeneous 3D: Z = f B / d.
  rig.Q = (cv::Mat_<double>(4, 4) << 1, 0, 0, -cx, 0, 1, 0, -cy, 0, 0, 0, focal, 0, 0, 1 / baseline, 0);
  return rig;
}

Rig synthetic_rig(const SyntheticScene& s) { return ideal_rig(s.size, s.focal, s.baseline); }

Sphere3d synthetic_ball(const SyntheticScene& s, std::int64_t n) {
  double t = 2 * std::numbers::pi * static_cast<double>(n % s.frames_per_cycle) / s.frames_per_cycle;
  double z = s.near + (s.far - s.near) * (0.5 - 0.5 * std::cos(t));
  // Stay inside the view: at most 60% of the half-width / half-height at that depth.
  double half_w = 0.6 * (s.size.width / 2.0) * z / s.focal, half_h = 0.6 * (s.size.height / 2.0) * z / s.focal;
  Sphere3d ball;
  ball.centre = {half_w * std::sin(t), half_h * std::sin(2 * t), z};
  ball.radius = s.ball_radius;
  ball.blob = 0;
  return ball;
}

SyntheticStereoRenderer::SyntheticStereoRenderer(const SyntheticScene& s) : scene_(s) {
  cv::RNG rng(s.seed);
  int wall_disparity = static_cast<int>(std::ceil(s.focal * s.baseline / s.wall_depth));
  // Blurred noise: texture at several scales, so block matching has something to match,
  // and grey (no hue) so the colour extractor sees only the ball.
  cv::Mat noise(s.size.height, s.size.width + wall_disparity + 1, CV_8U);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat coarse;
  cv::GaussianBlur(noise, coarse, cv::Size(0, 0), 3);
  cv::normalize(coarse, coarse, 40, 215, cv::NORM_MINMAX);
  cv::addWeighted(coarse, 0.7, noise, 0.3, 0, noise);
  cv::cvtColor(noise, wall_, cv::COLOR_GRAY2BGR);

  int r_max = static_cast<int>(std::ceil(s.focal * s.ball_radius / s.near)) + 2;
  cv::Mat ball_noise(2 * r_max + 1, 2 * r_max + 1, CV_32F);
  rng.fill(ball_noise, cv::RNG::UNIFORM, 0.6, 1.0);
  shading_ = ball_noise;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(s.hue, 220, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  ball_bgr_ = bgr.at<cv::Vec3b>(0, 0);
}

void SyntheticStereoRenderer::render(std::int64_t n, cv::Mat& left, cv::Mat& right, cv::Mat* disparity) const {
  const SyntheticScene& s = scene_;
  left.create(s.size, CV_8UC3);
  right.create(s.size, CV_8UC3);
  double d_wall = s.focal * s.baseline / s.wall_depth;
  int d_wall_px = static_cast<int>(std::lround(d_wall));
  // A point seen at x in the left image is at x - d in the right one.
  wall_(cv::Rect(0, 0, s.size.width, s.size.height)).copyTo(left);
  wall_(cv::Rect(d_wall_px, 0, s.size.width, s.size.height)).copyTo(right);
  if (disparity) {
    disparity->create(s.size, CV_32F);
    disparity->setTo(static_cast<float>(d_wall_px));
  }

  Sphere3d ball = synthetic_ball(s, n);
  double cx = (s.size.width - 1) / 2.0, cy = (s.size.height - 1) / 2.0;
  double u = s.focal * ball.centre.x / ball.centre.z + cx, v = s.focal * ball.centre.y / ball.centre.z + cy;
  double r = s.focal * ball.radius / ball.centre.z;
  double d = s.focal * s.baseline / ball.centre.z;
  int r_max = shading_.rows / 2;
  // The ball's texture moves with it, so both views see the same pattern d pixels apart.
  auto draw = [&](cv::Mat& img, double centre_u, cv::Mat* disp) {
    int x0 = std::max(0, static_cast<int>(std::floor(centre_u - r))), x1 = std::min(s.size.width - 1, static_cast<int>(std::ceil(centre_u + r)));
    int y0 = std::max(0, static_cast<int>(std::floor(v - r))), y1 = std::min(s.size.height - 1, static_cast<int>(std::ceil(v + r)));
    for (int y = y0; y <= y1; ++y) {
      cv::Vec3b* row = img.ptr<cv::Vec3b>(y);
      for (int x = x0; x <= x1; ++x) {
        double dx = x - centre_u, dy = y - v;
        if (dx * dx + dy * dy > r * r) continue;
        int tx = std::clamp(static_cast<int>(std::lround(dx)) + r_max, 0, shading_.cols - 1);
        int ty = std::clamp(static_cast<int>(std::lround(dy)) + r_max, 0, shading_.rows - 1);
        float k = shading_.at<float>(ty, tx);
        // Scaling all three channels keeps the hue exact.
        row[x] = {cv::saturate_cast<uchar>(ball_bgr_[0] * k), cv::saturate_cast<uchar>(ball_bgr_[1] * k),
                  cv::saturate_cast<uchar>(ball_bgr_[2] * k)};
        if (disp) disp->at<float>(y, x) = static_cast<float>(d);
      }
    }
  };
  draw(left, u, disparity);
  draw(right, u - d, nullptr);
}

}  // namespace mxr
