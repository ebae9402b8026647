// Synthetic marker scenes for the tests and benches: a marker's own image placed by a
// known pose through known intrinsics, rendered at 8x8 supersampling (nearest sampling,
// then area averaging) so its edges land where the projection says to ~1/16 px.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/camera_model.hpp"

namespace mxr::marker::synth {

struct TagPlacement {
  cv::Mat image;           // the marker's own image, CV_8UC1, white border included
  double black_lo = 0;     // the black square's edge in `image`, pixel-edge units
  double black_hi = 0;
  double size = 0.1;       // black square edge, metres
  cv::Matx33d rotation = cv::Matx33d::eye();  // marker frame -> camera
  cv::Vec3d translation{0, 0, 1};
};

// A tag36h11 (or other AprilTag family) tag.
TagPlacement apriltag(int id, double size, const cv::Matx33d& rotation, const cv::Vec3d& translation,
                      const std::string& family = "tag36h11");
// An OpenCV ArUco marker with a white margin one module wide.
TagPlacement aruco(int id, double size, const cv::Matx33d& rotation, const cv::Vec3d& translation,
                   int dictionary);

// Draws `tag` into `image` (CV_8UC1) in place. Distortion in `camera` is ignored.
void draw(cv::Mat& image, const TagPlacement& tag, const CameraModel& camera);

// Gaussian blur (sigma px, none if 0) then Gaussian noise (sigma grey levels), seeded.
void degrade(cv::Mat& image, double blur_sigma, double noise_sigma, std::uint64_t seed);

// Rotation from roll-pitch-yaw in degrees: R = Rz(yaw) Ry(pitch) Rx(roll).
cv::Matx33d rotation_deg(double roll, double pitch, double yaw);

// Angle of r_est^T r_true, degrees.
double rotation_error_deg(const cv::Matx33d& r_est, const cv::Matx33d& r_true);

}  // namespace mxr::marker::synth
