// Params shared by the marker nodes: the tag size that turns corners into a pose, through
// the camera (a `rig` input, a `camera` file, or fx, fy, cx, cy + dist: camera_model.hpp).
//
//   "tag_size": 0.16                          every marker is 16 cm (black square edge)
//   "tag_size": {"3": 0.05, "default": 0.16}  id 3 is 5 cm, the others 16 cm
//   "tag_size": {"3": 0.05}                   only id 3 gets a pose
//   "tag_size": 0                             no pose (the default)
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nodes/band_pool.hpp"
#include "nodes/camera_model.hpp"
#include "nodes/marker/pose_refine.hpp"
#include "nodes/marker/smooth.hpp"
#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr::marker {

// Edge length per marker id, from `tag_size`.
class TagSizes {
 public:
  explicit TagSizes(const json& tag_size);
  double of(int id) const;  // 0 when this id gets no pose
  bool any() const { return default_ > 0 || !by_id_.empty(); }

 private:
  double default_ = 0;
  std::map<int, double> by_id_;
};

// The rule behind tag_size, for the template below.
std::string check_tag_size(const json& tag_size);

enum class RefinePose { None, Photometric };

// What a detector node's params ask for: tag sizes when a pose is wanted (sizes stays
// empty when none is), the camera params, the refinement (none when refine_pose is none)
// and the temporal filter (none unless smooth is on).
struct PoseRequest {
  std::optional<TagSizes> sizes;
  CameraParamValues camera;
  std::optional<PoseRefineConfig> refine;
  std::optional<OneEuroConfig> smooth;
};

// tag_size, the camera params, refine_pose / refine_blur and smooth / smooth_min_cutoff /
// smooth_beta, for detector node class N.
template <class N>
struct PoseParams {
  using Camera = DistortedCameraParams<N>;
  static inline const ParamHandle<N, json> kTagSize{"tag_size"};
  static inline const ParamHandle<N, RefinePose> kRefinePose{
      "refine_pose", {{"none", RefinePose::None}, {"photometric", RefinePose::Photometric}}};
  static inline const ParamHandle<N, double> kRefineBlur{"refine_blur"};
  static inline const ParamHandle<N, bool> kSmooth{"smooth"};
  static inline const ParamHandle<N, double> kSmoothMinCutoff{"smooth_min_cutoff"}, kSmoothBeta{"smooth_beta"};

  static NodeSpec& declare(NodeSpec& spec) {
    spec.param(kTagSize, 0.0, "black square edge for pose: one size, or {\"<id>\": size, \"default\": size}; 0 = no pose")
        .unit("m")
        .check(check_tag_size);
    Camera::declare(spec);
    return spec
        .param(kRefinePose, RefinePose::Photometric,
               "after the corner pose: none, or photometric (align the tag's own image over its area; "
               "near head-on tags 0.3 deg instead of 3.4 deg worst rotation error at 40 px)")
        .param(kRefineBlur, 0.8, "the camera's Gaussian blur, for refine_pose: photometric")
        .range(0.2, 5)
        .unit("px")
        .param(kSmooth, false,
               "One Euro filter on each tag's pose over time (smooth.hpp): a still tag trembles less, "
               "a moving one is not held back; timed by the frames' capture times")
        .param(kSmoothMinCutoff, OneEuroConfig{}.min_cutoff, "smooth: the cutoff for a still tag (lower: steadier)")
        .range(0.01, 100)
        .unit("Hz")
        .param(kSmoothBeta, OneEuroConfig{}.beta,
               "smooth: how fast the cutoff rises with speed, per tag size or radian per second (higher: less lag)")
        .range(0, 1000);
  }
  static PoseRequest read(const Params& p) {
    PoseRequest r;
    if (TagSizes asked(p.get(kTagSize)); asked.any()) r.sizes = asked;
    r.camera = Camera::read(p);
    if (p.get(kRefinePose) == RefinePose::Photometric) r.refine = PoseRefineConfig{.blur = p.get(kRefineBlur)};
    if (p.get(kSmooth)) r.smooth = OneEuroConfig{.min_cutoff = p.get(kSmoothMinCutoff), .beta = p.get(kSmoothBeta)};
    return r;
  }
};

// Opens `camera` for a detector's request (its `rig` input is `rig_port`). Throws
// mxr::Error when a size asks for a pose that no camera can give, or the camera is given
// twice.
void open_pose_camera(const PoseRequest& request, const OpenContext& ctx, int rig_port, CameraInput& camera);

// Poses for the markers that have a size, through `camera`.
void set_marker_poses(Markers& markers, const TagSizes& sizes, const CameraModel& camera);

// A detector's refinement tracks, by marker id (pose_refine.hpp).
using RefineTracks = std::map<int, RefineTrack>;

// Refines the poses of the markers that have one (pose_refine.hpp) against `gray`, the
// frame they were found in; `template_of` gives a marker id's own image (a reference that
// stays valid; it is called on this thread only). The markers are shared among the
// pool's threads. Returns the markers that kept their corner pose, by id, and why.
// `tracks`, when given, carries each id's alignment to the next frame; it keeps the ids
// seen once in this frame (an id seen twice cannot say which tag is which).
std::vector<std::pair<int, RefineFallback>> refine_marker_poses(Markers& markers, const cv::Mat& gray, const TagSizes& sizes,
                         const CameraModel& camera, const PoseRefineConfig& config,
                         const std::function<const MarkerTemplate&(int id)>& template_of,
                         BandPool& pool, RefineTracks* tracks = nullptr);

// Smooths the poses of the markers that have one and a size, seen at `time`; their
// reprojection errors are those of the smoothed poses.
void smooth_marker_poses(Markers& markers, const TagSizes& sizes, const CameraModel& camera, PoseSmoother& smoother,
                         Nanos time);

}  // namespace mxr::marker
