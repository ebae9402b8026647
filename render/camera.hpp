// Camera math at the renderer's edge: OpenCV intrinsics and poses to OpenGL matrices.
// No GL calls here, so it is tested without a context.
//
// Vision nodes use the OpenCV camera frame (x right, y down, z forward, metres) and put
// the centre of the top-left pixel at (0, 0). The renderer keeps that frame as its eye
// space and projects straight to clip space, with the framebuffer holding the image's
// top row in row 0 (cv::Mat order): the usual "flip y and z" into OpenGL's eye space
// and the flip of the read-back cancel out, so glReadPixels needs no flip and only the
// blit to a window flips. Depth still maps near -> -1, far -> +1.
#pragma once

#include <array>
#include <glm/glm.hpp>
#include <opencv2/core.hpp>

#include "nodes/camera_model.hpp"
#include "nodes/types.hpp"

namespace mxr::render {

// One eye: its camera (K and image size; distortion is left to rectification) and where
// it is relative to the reference camera (the left camera of a rig, or the centre of a
// virtual pair): X_eye = from_reference * X_ref.
struct EyeCamera {
  CameraModel camera;
  glm::dmat4 from_reference{1.0};
};

// Clip-space projection of a camera-frame point: pixel (u, v) of cv::projectPoints lands
// on window coordinate (u + 0.5, v + 0.5) of a viewport of camera.size.
glm::dmat4 projection_from_K(const CameraModel& camera, double near, double far);

// Pixel coordinates (u, v) to clip space, for 2D overlays drawn in the image's pixels.
glm::dmat4 projection_from_pixels(int width, int height);

// A rigid transform (rotation, translation) as a 4x4 matrix.
glm::dmat4 rigid(const cv::Matx33d& R, const cv::Vec3d& t);

// Off-axis stereo (thesis 2.6.2): two eyes B apart around the reference camera, their
// frusta shifted (principal points moved) so they meet at screen depth S. A point at
// depth W then has parallax P = B (1 - S / W) on the screen plane.
std::array<EyeCamera, 2> off_axis_eyes(const CameraModel& centre, double interaxial,
                                       double screen_depth);

// Parallax on the screen plane in metres (2.6.1), and in pixels of an eye's image.
double parallax(double interaxial, double screen_depth, double depth);
double parallax_px(const CameraModel& camera, double interaxial, double screen_depth, double depth);

// AR stereo over a rig's rectified pair (the video mxr's graphs show): each eye with its
// own rectified camera, P1 and P2; the right one sits at X2 = X1 + t with P2 = K2 [I | t].
std::array<EyeCamera, 2> rig_eyes(const Rig& rig);

// The largest rectangle of `content`'s aspect ratio centred in `window` (letterbox or
// pillarbox), so resizing a window never stretches the picture.
cv::Rect letterbox(cv::Size content, cv::Size window);

}  // namespace mxr::render
