#include "render/camera.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/error.hpp"

namespace mxr::render {

glm::dmat4 projection_from_K(const CameraModel& camera, double near, double far) {
  const double w = camera.size.width, h = camera.size.height;
  glm::dmat4 P(0.0);  // glm is column-major: P[column][row]
  P[0][0] = 2 * camera.fx() / w;
  P[2][0] = 2 * (camera.cx() + 0.5) / w - 1;
  P[1][1] = 2 * camera.fy() / h;
  P[2][1] = 2 * (camera.cy() + 0.5) / h - 1;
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

std::array<EyeCamera, 2> off_axis_eyes(const CameraModel& centre, double interaxial,
                                       double screen_depth) {
  // The left eye sits at x = -B/2, so a reference point is B/2 further right from it.
  // Shifting its principal point by -f B / (2 S) puts a point at depth S on the pixel
  // the reference camera sees it on; the right eye mirrors it.
  const double shift = centre.fx() * interaxial / (2 * screen_depth);
  std::array<EyeCamera, 2> eyes{EyeCamera{centre, glm::dmat4(1.0)},
                                EyeCamera{centre, glm::dmat4(1.0)}};
  eyes[0].camera.K(0, 2) -= shift;
  eyes[0].from_reference[3][0] = interaxial / 2;
  eyes[1].camera.K(0, 2) += shift;
  eyes[1].from_reference[3][0] = -interaxial / 2;
  return eyes;
}

double parallax(double interaxial, double screen_depth, double depth) {
  return interaxial * (1 - screen_depth / depth);
}

double parallax_px(const CameraModel& camera, double interaxial, double screen_depth, double depth) {
  // One metre on the screen plane (depth S) covers fx / S pixels.
  return parallax(interaxial, screen_depth, depth) * camera.fx() / screen_depth;
}

std::array<EyeCamera, 2> rig_eyes(const Rig& rig) {
  if (rig.P2.rows != 3 || rig.P2.cols != 4 || rig.P2.type() != CV_64F)
    throw Error("rig has no 3x4 CV_64F P2 (rectified right projection) to place the right eye");
  const cv::Matx34d P2(rig.P2.ptr<double>());
  CameraModel right;
  right.K = cv::Matx33d(P2(0, 0), P2(0, 1), P2(0, 2), P2(1, 0), P2(1, 1), P2(1, 2), 0, 0, 1);
  right.size = rig.image_size;
  const cv::Vec3d t = right.K.inv() * cv::Vec3d(P2(0, 3), P2(1, 3), P2(2, 3));
  return {EyeCamera{rectified_left_camera(rig), glm::dmat4(1.0)},
          EyeCamera{right, rigid(cv::Matx33d::eye(), t)}};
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
