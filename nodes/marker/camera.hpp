// Pinhole intrinsics for marker pose: K and OpenCV distortion coefficients, read from a
// `camera` file or given as fx, fy, cx, cy (+ dist). Pixel convention: OpenCV's (the
// centre of the top-left pixel is (0, 0)), as for intrinsics calibrated with OpenCV.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mxr::marker {

struct CameraIntrinsics {
  cv::Matx33d K = cv::Matx33d::zeros();
  cv::Mat D;  // 1xN CV_64F (N = 0, 4, 5, 8, 12 or 14); empty = no distortion

  bool valid() const { return K(0, 0) > 0 && K(1, 1) > 0; }
};

CameraIntrinsics make_intrinsics(double fx, double fy, double cx, double cy,
                                 const std::vector<double>& dist = {});

// A cv::FileStorage file (YAML / XML) holding one of the key pairs K / D,
// camera_matrix / distortion_coefficients, K1 / D1 (a stereo rig file: the left camera)
// or M1 / D1 (OpenCV's stereo_calib sample). Throws mxr::Error naming the file and the
// keys it looked for.
CameraIntrinsics read_camera_file(const std::string& path);

}  // namespace mxr::marker
