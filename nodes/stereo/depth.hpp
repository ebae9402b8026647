// Depth from disparity (thesis 2.5.5, eq. 2.5.8: Z = f B / d) through the rig's Q matrix,
// 3D points, and a colour view of a disparity map.
#pragma once

#include <opencv2/core.hpp>

#include "nodes/types.hpp"

namespace mxr::stereo {

// depth: CV_32FC1 metres along z; NaN where the disparity is NaN, <= min_disparity, or
// puts the point behind the camera. points (if not null): CV_32FC3 (X, Y, Z) in the
// rectified left camera's frame, NaN where depth is.
void depth_from_disparity(const cv::Mat& disparity, const cv::Mat& Q, double min_disparity,
                          cv::Mat& depth, cv::Mat* points = nullptr);

// CV_8UC3: disparities from lo to hi through `colormap` (cv::COLORMAP_*); NaN is black.
// hi <= lo: use the frame's own largest valid disparity.
void colorize_disparity(const cv::Mat& disparity, double lo, double hi, int colormap,
                        cv::Mat& scaled, cv::Mat& valid, cv::Mat& out);

}  // namespace mxr::stereo
