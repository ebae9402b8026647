// Depth from disparity (thesis 2.5.5, eq. 2.5.8: Z = f B / d) through the rig's Q matrix,
// 3D points, and a colour view of a disparity map.
#pragma once

#include <opencv2/core.hpp>

#include "nodes/camera_model.hpp"
#include "nodes/types.hpp"

namespace mxr::stereo {

// depth: CV_32FC1 metres along z; NaN where the disparity is NaN, <= min_disparity, or
// puts the point behind the camera. points (if not null): CV_32FC3 (X, Y, Z) in the
// rectified left camera's frame, NaN where depth is.
void depth_from_disparity(const cv::Mat& disparity, const cv::Mat& Q, double min_disparity,
                          cv::Mat& depth, cv::Mat* points = nullptr);

// Bouguet's Q of a rectified pair whose left camera is `camera` (fx = fy assumed, as
// rectification makes them) and whose right camera sits `baseline` metres to its right.
cv::Mat q_matrix(const CameraModel& camera, double baseline);

// CV_8UC3: disparities from lo to hi through `colormap` (cv::COLORMAP_*); NaN is black.
// hi <= lo: use the frame's own largest valid disparity.
void colorize_disparity(const cv::Mat& disparity, double lo, double hi, int colormap,
                        cv::Mat& scaled, cv::Mat& valid, cv::Mat& out);

}  // namespace mxr::stereo
