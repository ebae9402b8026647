#include "nodes/marker/apriltag_node.hpp"

#include <opencv2/imgproc.hpp>

#include "nodes/marker/image_input.hpp"

namespace mxr::marker {

NodeSpec AprilTagNode::spec() {
  NodeSpec s("marker.apriltag", "AprilTag 3 fiducial markers with 6-DOF pose");
  s.input(kImage, "image", "image.gray8 or image.bgr8 to search")
      .latest_input(kRig, "rig", "the camera: the rig's rectified left one (else the camera params)")
      .output(kMarkers, "markers", "detected tags, corners in marker order, OpenCV pixels")
      .param(kFamily, "tag36h11", "tag family")
      .choices(apriltag_families())
      .param(kDecimate, 2.0, "find quads on an image this much smaller (1 = full size)")
      .range(1, 8)
      .param(kSigma, 0.0, "Gaussian blur before quad finding (noisy images)")
      .range(0, 10)
      .unit("px")
      .param(kThreads, 1, "detector worker threads")
      .range(1, 64)
      .param(kRefineEdges, true, "snap quad edges to strong gradients at full resolution")
      .param(kSharpening, 0.25, "sharpening of the decoded bit image")
      .range(0, 10)
      .param(kMinMargin, 0.0, "drop detections with a lower decision margin")
      .range(0, 255)
      .param(kMaxHamming, 2, "most bit errors corrected when decoding")
      .range(0, 3);
  return Pose::declare(s);
}

AprilTagConfig AprilTagNode::config(const Params& params) {
  AprilTagConfig c;
  c.family = params.get(kFamily);
  c.decimate = params.get(kDecimate);
  c.sigma = params.get(kSigma);
  c.threads = params.get(kThreads);
  c.refine_edges = params.get(kRefineEdges);
  c.sharpening = params.get(kSharpening);
  c.min_margin = params.get(kMinMargin);
  c.max_hamming = params.get(kMaxHamming);
  return c;
}

void AprilTagNode::open(const Params& params, OpenContext& ctx) {
  const AprilTagConfig c = config(params);
  pose_ = Pose::read(params);
  open_pose_camera(pose_, ctx, kRig.index, camera_);
  if (pose_.sizes && pose_.smooth) smoother_.emplace(*pose_.smooth);
  detector_ = std::make_unique<AprilTagDetector>(c);
  refine_pool_ = std::make_unique<BandPool>(c.threads);
}

void AprilTagNode::process(Context& ctx) {
  const cv::Mat& image = gray_or_bgr_input(ctx, kImage);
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
          if (added) it->second.image = apriltag_image(detector_->config().family, id, &it->second.black_lo, &it->second.black_hi);
          return it->second;
        },
        *refine_pool_, &refine_tracks_);
    for (const auto& [id, why] : kept) refine_fallback_(ctx.log(), "tag {}: {}", id, describe(why));
  }
  if (smoother_) smooth_marker_poses(markers, *pose_.sizes, *camera, *smoother_, ctx.capture());
  ctx.emit(kMarkers, std::move(markers));
}

void AprilTagNode::close(Context& ctx) { refine_fallback_.summary(ctx.log()); }

}  // namespace mxr::marker
