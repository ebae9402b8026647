#include "nodes/marker/apriltag_node.hpp"

#include <opencv2/imgproc.hpp>

#include "nodes/marker/image_input.hpp"

namespace mxr::marker {

NodeSpec AprilTagNode::spec() {
  NodeSpec s("marker.apriltag", "AprilTag 3 fiducial markers with 6-DOF pose");
  s.input(kImage, kAnyType, "image.gray8 or image.bgr8 to search")
      .output(kMarkers, "markers", "detected tags, corners in marker order, OpenCV pixels")
      .param("family", ParamKind::Enum, "tag36h11", "tag family")
      .choices(apriltag_families())
      .param("decimate", ParamKind::Float, 1.0, "find quads on an image this much smaller (1 = full size)")
      .range(1, 8)
      .param("sigma", ParamKind::Float, 0.0, "Gaussian blur before quad finding (noisy images)")
      .range(0, 10)
      .unit("px")
      .param("threads", ParamKind::Int, 1, "detector worker threads")
      .range(1, 64)
      .param("refine_edges", ParamKind::Bool, false, "snap quad edges to strong gradients at full resolution")
      .param("sharpening", ParamKind::Float, 0.25, "sharpening of the decoded bit image")
      .range(0, 10)
      .param("min_margin", ParamKind::Float, 0.0, "drop detections with a lower decision margin")
      .range(0, 255)
      .param("max_hamming", ParamKind::Int, 2, "most bit errors corrected when decoding")
      .range(0, 3);
  add_tag_size_param(s);
  add_intrinsics_params(s);
  add_refine_params(s);
  return s;
}

void AprilTagNode::open(const Params& params, OpenContext& ctx) {
  (void)ctx;
  AprilTagConfig c;
  c.family = params.str("family");
  c.decimate = params.number("decimate");
  c.sigma = params.number("sigma");
  c.threads = static_cast<int>(params.integer("threads"));
  c.refine_edges = params.flag("refine_edges");
  c.sharpening = params.number("sharpening");
  c.min_margin = params.number("min_margin");
  c.max_hamming = static_cast<int>(params.integer("max_hamming"));
  read_pose_request(params, sizes_, camera_);
  refine_ = read_refine_request(params);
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
  if (sizes_) set_marker_poses(markers, *sizes_, camera_);
  if (sizes_ && refine_)
    refine_marker_poses(markers, *gray, *sizes_, camera_, *refine_, [this](int id) -> const MarkerTemplate& {
      auto [it, added] = templates_.try_emplace(id);
      if (added) it->second.image = apriltag_image(detector_->config().family, id, &it->second.black_lo, &it->second.black_hi);
      return it->second;
    }, *refine_pool_);
  ctx.emit(kMarkers, std::move(markers));
}

}  // namespace mxr::marker
