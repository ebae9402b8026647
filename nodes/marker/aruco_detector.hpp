// OpenCV ArUco detection (Garrido-Jurado et al. 2014; OpenCV 4.6 contrib cv::aruco) with
// its results in mxr's marker type. ArUco already reports corners in marker order
// (top-left, top-right, bottom-right, bottom-left of the marker as drawn) and in OpenCV's
// pixel convention. One exception: OpenCV's DICT_APRILTAG_* codes are the AprilTag
// family's tags turned by 180 degrees, so for those the corners are turned back to follow
// the family's published images (and marker.apriltag). OpenCV 4.6 does not report how many
// bits it corrected or a decision margin: hamming is -1 and decision_margin 0.
#pragma once

#include <opencv2/aruco.hpp>
#include <optional>
#include <string>
#include <vector>

#include "nodes/marker/aruco_search.hpp"
#include "nodes/marker/pose_refine.hpp"
#include "nodes/types.hpp"

namespace mxr::marker {

struct ArucoConfig {
  std::string dictionary = "DICT_6X6_250";
  // none (OpenCV's default: whole-pixel corners), subpix, contour, apriltag.
  std::string corner_refinement = "none";
};

// The predefined dictionaries by their OpenCV names (DICT_4X4_50 ... DICT_APRILTAG_36h11).
const std::vector<std::string>& aruco_dictionaries();
int aruco_dictionary_id(const std::string& name);  // throws mxr::Error when unknown
const std::vector<std::string>& aruco_corner_refinements();

class ArucoDetector {
 public:
  explicit ArucoDetector(const ArucoConfig& config);  // throws mxr::Error on unknown names

  // `image` is CV_8UC1 or CV_8UC3, not empty. Replaces the contents of `out`. Markers not inside
  // the image with half a module of quiet zone round them are dropped (border.hpp).
  void detect(const cv::Mat& image, Markers& out);

  // Marker `id`'s own image in marker orientation, with a one-module white quiet zone
  // (detection needs one).
  MarkerTemplate marker_template(int id) const;

 private:
  ArucoConfig config_;
  cv::Ptr<cv::aruco::Dictionary> dictionary_;
  cv::Ptr<cv::aruco::DetectorParameters> params_;
  std::optional<ArucoSearch> search_;  // detectMarkers' search, faster; not for every refinement
  int first_corner_ = 0;  // ArUco corner that is the marker's top-left
  cv::Mat gray_;
  std::vector<std::vector<cv::Point2f>> corners_;
  std::vector<int> ids_;
};

}  // namespace mxr::marker
