#include "nodes/marker/aruco_node.hpp"

#include <opencv2/imgproc.hpp>

#include "nodes/marker/image_input.hpp"

namespace mxr::marker {

NodeSpec ArucoNode::spec() {
  NodeSpec s("marker.aruco", "OpenCV ArUco fiducial markers with 6-DOF pose");
  s.input(kImage, "image", "image.gray8 or image.bgr8 to search")
      .latest_input(kRig, "rig", "the camera: the rig's rectified left one (else the camera params)")
      .output(kMarkers, "markers", "detected markers, corners in marker order, OpenCV pixels")
      .param(kDictionary, "DICT_6X6_250", "predefined ArUco dictionary")
      .choices(aruco_dictionaries())
      .param(kCornerRefinement, "none", "corner refinement after detection (subpix for pose)")
      .choices(aruco_corner_refinements())
      .param(kThreads, 1, "pose refinement threads (the search's follow the partition's threads)")
      .range(1, 64);
  return Pose::declare(s);
}

void ArucoNode::open(const Params& params, OpenContext& ctx) {
  ArucoConfig c;
  c.dictionary = params.get(kDictionary);
  c.corner_refinement = params.get(kCornerRefinement);
  pose_ = Pose::read(params);
  open_pose_camera(pose_, ctx, kRig.index, camera_);
  if (pose_.sizes && pose_.smooth) smoother_.emplace(*pose_.smooth);
  detector_ = std::make_unique<ArucoDetector>(c);
  refine_pool_ = std::make_unique<BandPool>(params.get(kThreads));
}

void ArucoNode::process(Context& ctx) {
  const cv::Mat& image = gray_or_bgr_input(ctx, kImage);
  // Grey once, for the search (which would convert a BGR image itself) and the refinement.
  const cv::Mat* gray = &image;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray_, cv::COLOR_BGR2GRAY);
    gray = &gray_;
  }
  Markers markers;
  detector_->detect(*gray, markers);
  const CameraModel* camera = camera_.get(ctx.get(kRig));
  if (pose_.sizes) set_marker_poses(markers, *pose_.sizes, *camera);
  if (pose_.sizes && pose_.refine) {
    const auto kept = refine_marker_poses(
        markers, *gray, *pose_.sizes, *camera, *pose_.refine,
        [this](int id) -> const MarkerTemplate& {
          auto [it, added] = templates_.try_emplace(id);
          if (added) it->second = detector_->marker_template(id);
          return it->second;
        },
        *refine_pool_, &refine_tracks_);
    for (const auto& [id, why] : kept) refine_fallback_(ctx.log(), "tag {}: {}", id, describe(why));
  }
  if (smoother_) smooth_marker_poses(markers, *pose_.sizes, *camera, *smoother_, ctx.capture());
  ctx.emit(kMarkers, std::move(markers));
}

void ArucoNode::close(Context& ctx) { refine_fallback_.summary(ctx.log()); }

}  // namespace mxr::marker
