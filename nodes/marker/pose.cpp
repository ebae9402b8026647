#include "nodes/marker/pose.hpp"

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <vector>

namespace mxr::marker {

namespace {

double rms_distance(const std::vector<cv::Point2d>& a, const std::array<cv::Point2f, 4>& b) {
  double sum = 0;
  for (int i = 0; i < 4; ++i) {
    double dx = a[i].x - b[i].x, dy = a[i].y - b[i].y;
    sum += dx * dx + dy * dy;
  }
  return std::sqrt(sum / 4);
}

// Twice the signed area of the quad (shoelace).
double twice_area(const std::array<cv::Point2f, 4>& c) {
  double a = 0;
  for (int i = 0; i < 4; ++i) a += double(c[i].x) * c[(i + 1) % 4].y - double(c[(i + 1) % 4].x) * c[i].y;
  return a;
}

}  // namespace

std::array<cv::Point3d, 4> marker_object_points(double size) {
  double h = size / 2;
  return {cv::Point3d(-h, -h, 0), cv::Point3d(h, -h, 0), cv::Point3d(h, h, 0),
          cv::Point3d(-h, h, 0)};
}

MarkerPose estimate_marker_pose(const std::array<cv::Point2f, 4>& corners, double size,
                                const CameraModel& camera) {
  // General planar IPPE on the marker frame's own points, not SOLVEPNP_IPPE_SQUARE: that
  // one's frame has y up and z out, and OpenCV 4.6 returns rotation = identity there (90 px
  // reprojection error) for an exactly head-on marker, whose true rotation is 180 deg.
  std::array<cv::Point3d, 4> obj = marker_object_points(size);
  std::vector<cv::Point3d> object(obj.begin(), obj.end());
  std::vector<cv::Point2d> image(corners.begin(), corners.end());
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat K(camera.K);
  MarkerPose best;
  best.reprojection_error = std::numeric_limits<double>::infinity();
  if (std::abs(twice_area(corners)) < 2.0) return best;  // under 1 px^2: no pose to find
  try {
    cv::solvePnPGeneric(object, image, K, camera.D, rvecs, tvecs, false,
                        cv::SOLVEPNP_IPPE);
  } catch (const cv::Exception&) {
    return best;  // degenerate corners (collinear, coincident): no pose
  }
  std::vector<cv::Point2d> projected;
  for (std::size_t i = 0; i < rvecs.size(); ++i) {
    cv::projectPoints(object, rvecs[i], tvecs[i], K, camera.D, projected);
    double err = rms_distance(projected, corners);
    if (err >= best.reprojection_error) continue;
    cv::Rodrigues(rvecs[i], best.rotation);
    best.translation = cv::Vec3d(tvecs[i].ptr<double>());
    best.reprojection_error = err;
  }
  return best;
}

double corner_reprojection_error(const std::array<cv::Point2f, 4>& corners, double size,
                                 const cv::Matx33d& rotation, const cv::Vec3d& translation,
                                 const CameraModel& camera) {
  std::array<cv::Point2f, 4> p = project_marker(size, rotation, translation, camera);
  return rms_distance(std::vector<cv::Point2d>(p.begin(), p.end()), corners);
}

void set_marker_pose(Marker& marker, double size, const CameraModel& camera) {
  MarkerPose pose = estimate_marker_pose(marker.corners, size, camera);
  marker.has_pose = std::isfinite(pose.reprojection_error);
  if (!marker.has_pose) return;
  marker.rotation = pose.rotation;
  marker.translation = pose.translation;
  marker.reprojection_error = pose.reprojection_error;
}

std::array<cv::Point2f, 4> project_marker(double size, const cv::Matx33d& rotation,
                                          const cv::Vec3d& translation,
                                          const CameraModel& camera) {
  std::array<cv::Point3d, 4> obj = marker_object_points(size);
  std::vector<cv::Point3d> object(obj.begin(), obj.end());
  cv::Vec3d rvec;
  cv::Rodrigues(rotation, rvec);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(object, rvec, translation, cv::Mat(camera.K), camera.D, projected);
  return {cv::Point2f(projected[0]), cv::Point2f(projected[1]), cv::Point2f(projected[2]),
          cv::Point2f(projected[3])};
}

}  // namespace mxr::marker
