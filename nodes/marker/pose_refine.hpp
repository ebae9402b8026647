// Marker pose refined by direct photometric alignment of the marker's own image (its bit
// code) over the tag area: Gauss-Newton on the 6-DOF pose plus a gain and bias, starting
// from the corner pose (pose.hpp). The model of each image sample is
//   I(project(pose, P)) = bias + gain * (template blurred by the camera's blur)(P),
// sampled wherever the blurred template has a gradient (every module edge, not only the
// outer square's four corners). A near head-on tag's tilt shows only as a keystone of a
// few hundredths of a pixel; thousands of edge samples fix it far better than four corners
// (Lucas & Kanade 1981; Baker & Matthews 2004, forward additive on SE(3)).
#pragma once

#include <memory>
#include <opencv2/core.hpp>

#include "nodes/camera_model.hpp"
#include "nodes/marker/pose.hpp"

namespace mxr::marker {

// The marker's own image, one module per pixel, in marker orientation (as drawn: the
// top-left corner of its black square first), CV_8UC1, with its white border.
struct MarkerTemplate {
  cv::Mat image;
  double black_lo = 0;  // the black square's edges, pixel-edge units (0 = the image's left edge)
  double black_hi = 0;
};

struct PoseRefineConfig {
  double blur = 0.8;       // px, the camera's Gaussian blur (optics + demosaicing)
  int max_iterations = 20;
  double max_shift = 2.0;  // px: a refined corner further than this from the start is not trusted
};

// Why a refinement kept the start pose.
enum class RefineFallback { None, TooSmall, OutOfImage, Degenerate, RanAway };
// "the tag is under 8 px", ...: what a user reads in the node's warning.
const char* describe(RefineFallback why);

// One tag's alignment carried from frame to frame. A tag that has hardly moved (its corner
// pose within max_shift of the last result, and of the pose its samples were built at)
// starts from the last result, with the samples and normal equations it ended with: one
// pass over the samples (and a sparse one for the photometry), where a fresh start builds
// them and makes several. It ends as close to the truth (tests/marker/test_refine_track.cpp);
// bench_marker BM_PoseRefineTracked.
class RefineTrack {
 public:
  RefineTrack();
  ~RefineTrack();
  RefineTrack(RefineTrack&&) noexcept;
  RefineTrack& operator=(RefineTrack&&) noexcept;

  // Whether the last refinement started where the one before it ended.
  bool resumed() const { return resumed_; }

 private:
  friend MarkerPose refine_marker_pose(const cv::Mat&, const MarkerTemplate&, double, const CameraModel&,
                                       const MarkerPose&, const PoseRefineConfig&, RefineFallback*, RefineTrack*);
  struct Memory;
  std::unique_ptr<Memory> memory_;
  bool resumed_ = false;
};

// `gray` is CV_8UC1. Returns `start` unchanged when the tag is too small (under 8 px), too
// little of it is inside the image, its normal equations are singular, or the alignment
// runs away from the start; `fallback`, when given, receives which (None when refined).
// The result's reprojection_error is left as in `start` (it is about the detected corners).
// `track`, when given, is this tag's from the frames before (one track per tag, not shared
// between threads); a fallback empties it.
MarkerPose refine_marker_pose(const cv::Mat& gray, const MarkerTemplate& tag, double size,
                              const CameraModel& camera, const MarkerPose& start,
                              const PoseRefineConfig& config = {}, RefineFallback* fallback = nullptr,
                              RefineTrack* track = nullptr);

}  // namespace mxr::marker
