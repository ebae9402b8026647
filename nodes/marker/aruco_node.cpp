#include "nodes/marker/aruco_node.hpp"

#include <opencv2/imgproc.hpp>

#include "nodes/marker/image_input.hpp"

namespace mxr::marker {

NodeSpec ArucoNode::spec() {
  NodeSpec s("marker.aruco", "OpenCV ArUco fiducial markers with 6-DOF pose");
  s.input(kImage, kAnyType, "image.gray8 or image.bgr8 to search")
      .output(kMarkers, "markers", "detected markers, corners in marker order, OpenCV pixels")
      .param("dictionary", ParamKind::Enum, "DICT_6X6_250", "predefined ArUco dictionary")
      .choices(aruco_dictionaries())
      .param("corner_refinement", ParamKind::Enum, "none", "corner refinement after detection (subpix for pose)")
      .choices(aruco_corner_refinements());
  add_tag_size_param(s);
  add_intrinsics_params(s);
  add_refine_params(s);
  return s;
}

void ArucoNode::open(const Params& params, OpenContext& ctx) {
  (void)ctx;
  ArucoConfig c;
  c.dictionary = params.str("dictionary");
  c.corner_refinement = params.str("corner_refinement");
  read_pose_request(params, sizes_, camera_);
  refine_ = read_refine_request(params);
  detector_ = std::make_unique<ArucoDetector>(c);
  refine_pool_ = std::make_unique<BandPool>(cv::getNumThreads());
}

void ArucoNode::process(Context& ctx) {
  const cv::Mat& image = gray_or_bgr_input(ctx, kImage);
  Markers markers;
  detector_->detect(image, markers);
  if (sizes_) set_marker_poses(markers, *sizes_, camera_);
  if (sizes_ && refine_) {
    const cv::Mat* gray = &image;
    if (image.channels() == 3) {
      cv::cvtColor(image, gray_, cv::COLOR_BGR2GRAY);
      gray = &gray_;
    }
    refine_marker_poses(markers, *gray, *sizes_, camera_, *refine_, [this](int id) -> const MarkerTemplate& {
      auto [it, added] = templates_.try_emplace(id);
      if (added) it->second = detector_->marker_template(id);
      return it->second;
    }, *refine_pool_);
  }
  ctx.emit(kMarkers, std::move(markers));
}

}  // namespace mxr::marker
