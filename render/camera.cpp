#include "render/camera.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/error.hpp"

namespace mxr::render {

Intrinsics intrinsics_from(const cv::Mat& K, cv::Size image_size) {
  if (K.rows != 3 || K.cols != 3)
    throw Error("camera matrix must be 3x3 (got " + std::to_string(K.rows) + "x" +
                std::to_string(K.cols) + ")");
  cv::Mat k;
  K.convertTo(k, CV_64F);
  return {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2),
          image_size.width, image_size.height};
}

glm::dmat4 projection_from_K(const Intrinsics& K, double near, double far) {
  const double w = K.width, h = K.height;
  glm::dmat4 P(0.0);  // glm is column-major: P[column][row]
  P[0][0] = 2 * K.fx / w;
  P[2][0] = 2 * (K.cx + 0.5) / w - 1;
  P[1][1] = 2 * K.fy / h;
  P[2][1] = 2 * (K.cy + 0.5) / h - 1;
  P[2][2] = (far + near) / (far - near);
  P[3][2] = -2 * far * near / (far - near);
  P[2][3] = 1;  // w_clip = z: the camera looks down +z
  return P;
}

glm::dmat4 projection_from_pixels(int width, int height) {
  glm::dmat4 P(1.0);
  P[0][0] = 2.0 / width;
  P[3][0] = 1.0 / width - 1;
  P[1][1] = 2.0 / height;
  P[3][1] = 1.0 / height - 1;
  return P;
}

glm::dmat4 rigid(const cv::Matx33d& R, const cv::Vec3d& t) {
  glm::dmat4 M(1.0);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M[c][r] = R(r, c);
    M[3][r] = t[r];
  }
  return M;
}

std::array<EyeCamera, 2> off_axis_eyes(const Intrinsics& centre, double interaxial,
                                       double screen_depth) {
  // The left eye sits at x = -B/2, so a reference point is B/2 further right from it.
  // Shifting its principal point by -f B / (2 S) puts a point at depth S on the pixel
  // the reference camera sees it on; the right eye mirrors it.
  const double shift = centre.fx * interaxial / (2 * screen_depth);
  std::array<EyeCamera, 2> eyes{EyeCamera{centre, glm::dmat4(1.0)},
                                EyeCamera{centre, glm::dmat4(1.0)}};
  eyes[0].K.cx -= shift;
  eyes[0].from_reference[3][0] = interaxial / 2;
  eyes[1].K.cx += shift;
  eyes[1].from_reference[3][0] = -interaxial / 2;
  return eyes;
}

double parallax(double interaxial, double screen_depth, double depth) {
  return interaxial * (1 - screen_depth / depth);
}

double parallax_px(const Intrinsics& K, double interaxial, double screen_depth, double depth) {
  // One metre on the screen plane (depth S) covers fx / S pixels.
  return parallax(interaxial, screen_depth, depth) * K.fx / screen_depth;
}

std::array<EyeCamera, 2> rig_eyes(const cv::Mat& K1, const cv::Mat& K2, const cv::Mat& R,
                                  const cv::Mat& T, cv::Size image_size) {
  if (R.total() != 9 || T.total() != 3)
    throw Error("rig needs R (3x3) and T (3x1) to place the right eye (got R " +
                std::to_string(R.total()) + " values, T " + std::to_string(T.total()) + ")");
  cv::Mat r, t;
  R.convertTo(r, CV_64F);
  T.convertTo(t, CV_64F);
  const cv::Matx33d rot(r.ptr<double>());
  const cv::Vec3d tr(t.ptr<double>());
  return {EyeCamera{intrinsics_from(K1, image_size), glm::dmat4(1.0)},
          EyeCamera{intrinsics_from(K2, image_size), rigid(rot, tr)}};
}

cv::Rect letterbox(cv::Size content, cv::Size window) {
  if (content.area() == 0 || window.area() == 0) return {0, 0, window.width, window.height};
  const double scale = std::min(static_cast<double>(window.width) / content.width,
                                static_cast<double>(window.height) / content.height);
  const int w = static_cast<int>(std::lround(content.width * scale));
  const int h = static_cast<int>(std::lround(content.height * scale));
  return {(window.width - w) / 2, (window.height - h) / 2, w, h};
}

}  // namespace mxr::render
