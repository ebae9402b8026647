// Params shared by the marker nodes: camera intrinsics (a `camera` file or fx, fy, cx, cy
// + dist) and the tag size that turns corners into a pose.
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
#include "nodes/marker/camera.hpp"
#include "nodes/marker/pose_refine.hpp"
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

// The rules behind the params, for the templates below.
std::string check_tag_size(const json& tag_size);
std::string check_dist(const json& dist);
// "" when the intrinsics params make sense together, else what is wrong.
std::string intrinsics_rule(const std::string& file, double fx, double fy, const std::vector<double>& dist);
// None when neither a camera file nor fx and fy are given; throws mxr::Error when the
// file cannot be read.
std::optional<CameraIntrinsics> intrinsics_from(const std::string& file, double fx, double fy, double cx,
                                                double cy, const std::vector<double>& dist);

// camera, fx, fy, cx, cy, dist, for node class N.
template <class N>
struct IntrinsicsParams {
  static inline const ParamHandle<N, InputPath> kCamera{"camera"};
  static inline const ParamHandle<N, double> kFx{"fx"}, kFy{"fy"}, kCx{"cx"}, kCy{"cy"};
  static inline const ParamHandle<N, std::vector<double>> kDist{"dist"};

  static NodeSpec& declare(NodeSpec& spec) {
    return spec
        .param(kCamera, "", "intrinsics file (cv::FileStorage): K / D, camera_matrix / distortion_coefficients, a rig's K1 / D1, or M1 / D1")
        .param(kFx, 0.0, "focal length x, when no camera file (0 = not given)")
        .range(0, std::nullopt)
        .unit("px")
        .param(kFy, 0.0, "focal length y, when no camera file (0 = not given)")
        .range(0, std::nullopt)
        .unit("px")
        .param(kCx, 0.0, "principal point x (OpenCV pixel convention)")
        .unit("px")
        .param(kCy, 0.0, "principal point y (OpenCV pixel convention)")
        .unit("px")
        .param(kDist, {}, "OpenCV distortion coefficients k1 k2 p1 p2 [k3 ...], with fx..cy")
        .check(check_dist)
        .rule("a camera file or fx, fy (> 0), cx, cy, not both", [](const Params& p) {
          return intrinsics_rule(p.get(kCamera), p.get(kFx), p.get(kFy), p.get(kDist));
        });
  }
  static std::optional<CameraIntrinsics> read(const Params& p) {
    return intrinsics_from(p.get(kCamera), p.get(kFx), p.get(kFy), p.get(kCx), p.get(kCy), p.get(kDist));
  }
};

enum class RefinePose { None, Photometric };

// What a detector node's params ask for: tag sizes and the camera when a pose is wanted
// (sizes stays empty when none is), and the refinement (none when refine_pose is none).
struct PoseRequest {
  std::optional<TagSizes> sizes;
  CameraIntrinsics camera;
  std::optional<PoseRefineConfig> refine;
};

// tag_size, the intrinsics and refine_pose / refine_blur, for detector node class N.
template <class N>
struct PoseParams {
  using Intrinsics = IntrinsicsParams<N>;
  static inline const ParamHandle<N, json> kTagSize{"tag_size"};
  static inline const ParamHandle<N, RefinePose> kRefinePose{
      "refine_pose", {{"none", RefinePose::None}, {"photometric", RefinePose::Photometric}}};
  static inline const ParamHandle<N, double> kRefineBlur{"refine_blur"};

  static NodeSpec& declare(NodeSpec& spec) {
    spec.param(kTagSize, 0.0, "black square edge for pose: one size, or {\"<id>\": size, \"default\": size}; 0 = no pose")
        .unit("m")
        .check(check_tag_size);
    Intrinsics::declare(spec);
    return spec
        .param(kRefinePose, RefinePose::Photometric,
               "after the corner pose: none, or photometric (align the tag's own image over its area; "
               "near head-on tags 0.3 deg instead of 3.4 deg worst rotation error at 40 px)")
        .param(kRefineBlur, 0.8, "the camera's Gaussian blur, for refine_pose: photometric")
        .range(0.2, 5)
        .unit("px")
        .rule(kTagSize, "a pose needs intrinsics", [](const Params& p) {
          return TagSizes(p.get(kTagSize)).any() && p.get(Intrinsics::kCamera).empty() && p.get(Intrinsics::kFx) == 0
                     ? std::string("asks for a pose but no intrinsics are given: set 'camera' or fx, fy, cx, cy")
                     : std::string();
        });
  }
  static PoseRequest read(const Params& p) {
    PoseRequest r;
    TagSizes asked(p.get(kTagSize));
    std::optional<CameraIntrinsics> given = Intrinsics::read(p);  // a bad file fails even without a size
    if (asked.any() && given) {
      r.sizes = asked;
      r.camera = *given;
    }
    if (p.get(kRefinePose) == RefinePose::Photometric) r.refine = PoseRefineConfig{.blur = p.get(kRefineBlur)};
    return r;
  }
};

// Poses for the markers that have a size, through `camera`.
void set_marker_poses(Markers& markers, const TagSizes& sizes, const CameraIntrinsics& camera);

// Refines the poses of the markers that have one (pose_refine.hpp) against `gray`, the
// frame they were found in; `template_of` gives a marker id's own image (a reference that
// stays valid; it is called on this thread only). The markers are shared among the
// pool's threads. Returns the markers that kept their corner pose, by id, and why.
std::vector<std::pair<int, RefineFallback>> refine_marker_poses(Markers& markers, const cv::Mat& gray, const TagSizes& sizes,
                         const CameraIntrinsics& camera, const PoseRefineConfig& config,
                         const std::function<const MarkerTemplate&(int id)>& template_of,
                         BandPool& pool);

}  // namespace mxr::marker
