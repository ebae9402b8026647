// marker.aruco: OpenCV ArUco fiducials, the same `markers` output as marker.apriltag so a
// graph can swap one for the other.
//
//   inputs:  image    image: image.gray8 or image.bgr8
//            rig      rig, optional (newest): the camera, its rectified left one (P1)
//   outputs: markers  markers: id, family (the dictionary name), corners (marker order:
//                     top-left, top-right, bottom-right, bottom-left as the marker is
//                     drawn; OpenCV pixels), centre (diagonals' crossing), hamming = -1
//                     (OpenCV 4.6 does not report it); pose as marker.apriltag
//   params:  dictionary (DICT_4X4_50 ... DICT_APRILTAG_36h11), corner_refinement
//            (none = OpenCV's default, whole-pixel corners; subpix, contour, apriltag),
//            tag_size, camera or fx, fy, cx, cy, dist (without a rig), refine_pose, refine_blur (as
//            marker.apriltag's: photometric alignment of the marker's image, the default),
//            smooth, smooth_min_cutoff, smooth_beta (as marker.apriltag's: a One Euro filter),
//            threads (the pose refinement's; OpenCV's search follows the partition's threads:
//            nodes/opencv_parallel.hpp)
//
// For pose set corner_refinement: subpix; whole-pixel corners cost ~0.5 px per corner.
// ArUco needs a white quiet zone round the black square: on a mid-grey background with a
// one-module margin it finds the margin's outline and rejects it.
//
//   {"id": "aruco", "type": "marker.aruco",
//    "params": {"dictionary": "DICT_6X6_250", "corner_refinement": "subpix", "tag_size": 0.05,
//               "camera": "calib/left.yml"}}
//
// OpenCV's own pose convention (y up, z out of the marker) is not used: poses are in
// DESIGN.md's marker frame (x right, y down, z into the marker), as marker.apriltag's.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "nodes/marker/aruco_detector.hpp"
#include "nodes/marker/pose_params.hpp"
#include "runtime/log.hpp"

namespace mxr::marker {

class ArucoNode : public NodeBase<ArucoNode> {
 public:
  using Pose = PoseParams<ArucoNode>;
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr In<Rig> kRig{1, "rig"};
  static constexpr Out<Markers> kMarkers{0, "markers"};
  static inline const Param<std::string> kDictionary{"dictionary"}, kCornerRefinement{"corner_refinement"};
  static inline const Param<int> kThreads{"threads"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

 private:
  std::unique_ptr<ArucoDetector> detector_;
  PoseRequest pose_;
  CameraInput camera_;
  std::map<int, MarkerTemplate> templates_;
  RefineTracks refine_tracks_;  // a still tag starts its alignment where the last frame's ended
  std::optional<PoseSmoother> smoother_;  // smooth: true
  WarnOnce refine_fallback_{"photometric pose refinement fell back to the corner pose"};
  std::unique_ptr<BandPool> refine_pool_;  // `threads`
  cv::Mat gray_;
};

}  // namespace mxr::marker
