// marker.apriltag: AprilTag 3 fiducials and their pose (thesis 3.5.2, 5.2.3: the marker
// tracker; the thesis wrapped ALVAR).
//
//   inputs:  image    image: image.gray8 or image.bgr8
//            rig      rig, optional (newest): the camera, its rectified left one (P1)
//   outputs: markers  markers: id, family, corners (marker order: top-left, top-right,
//                     bottom-right, bottom-left as the tag is drawn; OpenCV pixel
//                     convention), centre, hamming, decision margin; with tag_size and
//                     intrinsics also rotation (marker -> camera), translation (m) and
//                     reprojection error (px, RMS over the corners)
//   params:  family, decimate, sigma, threads, refine_edges, sharpening, min_margin,
//            max_hamming (libapriltag's detector settings), tag_size (see pose_params.hpp),
//            camera or fx, fy, cx, cy, dist (without a rig), refine_pose (none | photometric, the default),
//            refine_blur (px, the camera's blur that refine_pose models), smooth (a One Euro
//            filter on each tag's pose over time, smooth.hpp) with smooth_min_cutoff, smooth_beta
//
//   {"id": "tags", "type": "marker.apriltag",
//    "params": {"family": "tag36h11", "tag_size": 0.16, "camera": "calib/left.yml"}}
//
// Defaults are libapriltag's (decimate 2, refine_edges on). decimate: 1 finds more small
// tags (in the shared photos 12 of 12 instead of 9, 25 of 25 instead of 18, 13-31 px) at
// about four times the cost (bench_marker, VGA); with refine_edges: false it reproduces
// AprilTag's regression references.
// Pose: planar IPPE, the lower-reprojection-error solution of the two (pose.hpp), then
// aligned photometrically over the whole tag (pose_refine.hpp): on synthetic 40 px tags
// (blur 0.8 px, noise 2 grey levels) the worst rotation error near head-on drops from
// 4.1 to 0.35 deg, at 20..60 deg of tilt from 0.41 to 0.06 deg, for under half the
// detection's time (ten 60 px tags; a tenth for one 128 px tag). Each id's template is
// made once, on its first sighting.
// A fresh Markers vector is emitted per frame (a few hundred bytes); the grey conversion
// buffer is reused.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "nodes/marker/apriltag_detector.hpp"
#include "nodes/marker/pose_params.hpp"
#include "runtime/log.hpp"

namespace mxr::marker {

class AprilTagNode : public NodeBase<AprilTagNode> {
 public:
  using Pose = PoseParams<AprilTagNode>;
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr In<Rig> kRig{1, "rig"};
  static constexpr Out<Markers> kMarkers{0, "markers"};
  static inline const Param<std::string> kFamily{"family"};
  static inline const Param<double> kDecimate{"decimate"}, kSigma{"sigma"}, kSharpening{"sharpening"},
      kMinMargin{"min_margin"};
  static inline const Param<int> kThreads{"threads"}, kMaxHamming{"max_hamming"};
  static inline const Param<bool> kRefineEdges{"refine_edges"};
  static NodeSpec spec();
  // The detector's settings as a node's validated params give them.
  static AprilTagConfig config(const Params& params);

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

 private:
  std::unique_ptr<AprilTagDetector> detector_;
  PoseRequest pose_;
  CameraInput camera_;
  std::map<int, MarkerTemplate> templates_;
  RefineTracks refine_tracks_;  // a still tag starts its alignment where the last frame's ended
  std::optional<PoseSmoother> smoother_;  // smooth: true
  WarnOnce refine_fallback_{"photometric pose refinement fell back to the corner pose"};
  std::unique_ptr<BandPool> refine_pool_;  // the detector's thread count
  cv::Mat gray_;
};

}  // namespace mxr::marker
