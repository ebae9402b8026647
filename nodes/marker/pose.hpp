// Marker pose from its four corners: planar PnP (IPPE, Collins & Bartoli 2014) giving the two poses a square's image cannot tell apart, keeping the one with the
// lower reprojection error.
//
// Corners come in marker order: the top-left, top-right, bottom-right, bottom-left corner
// of the marker's black square as its own image is drawn (clockwise in an upright view).
// The pose is in DESIGN.md's marker frame: origin at the centre of the black square, x to
// the right, y down, z into the marker; rotation maps marker to camera coordinates, so a
// marker seen head-on and upright has rotation = identity.
#pragma once

#include <array>
#include <opencv2/core.hpp>

#include "nodes/camera_model.hpp"
#include "nodes/types.hpp"

namespace mxr::marker {

struct MarkerPose {
  cv::Matx33d rotation = cv::Matx33d::eye();
  cv::Vec3d translation{0, 0, 0};
  double reprojection_error = 0;  // px, RMS distance over the four corners
};

// The corners of a black square of edge `size` in the marker frame, in marker order.
std::array<cv::Point3d, 4> marker_object_points(double size);

MarkerPose estimate_marker_pose(const std::array<cv::Point2f, 4>& corners, double size,
                                const CameraModel& camera);

// RMS distance (px) between `corners` and where the pose projects the marker's corners.
double corner_reprojection_error(const std::array<cv::Point2f, 4>& corners, double size,
                                 const cv::Matx33d& rotation, const cv::Vec3d& translation,
                                 const CameraModel& camera);

// Fills rotation, translation, reprojection_error and has_pose of `marker`.
void set_marker_pose(Marker& marker, double size, const CameraModel& camera);

// Where the marker's corners land in the image for a pose (the forward model of the above).
std::array<cv::Point2f, 4> project_marker(double size, const cv::Matx33d& rotation,
                                          const cv::Vec3d& translation,
                                          const CameraModel& camera);

}  // namespace mxr::marker
