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

#include "nodes/band_pool.hpp"
#include "nodes/marker/camera.hpp"
#include "nodes/marker/pose_refine.hpp"
#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr::marker {

// camera, fx, fy, cx, cy, dist.
void add_intrinsics_params(NodeSpec& spec);
// None when neither a camera file nor fx and fy are given; throws mxr::Error when both
// are, or when the file cannot be read.
std::optional<CameraIntrinsics> read_intrinsics(const Params& params);

void add_tag_size_param(NodeSpec& spec);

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

// Poses for the markers that have a size, through `camera`.
void set_marker_poses(Markers& markers, const TagSizes& sizes, const CameraIntrinsics& camera);

// refine_pose (none | photometric) and refine_blur.
void add_refine_params(NodeSpec& spec);
// None when refine_pose is none.
std::optional<PoseRefineConfig> read_refine_request(const Params& params);

// Refines the poses of the markers that have one (pose_refine.hpp) against `gray`, the
// frame they were found in; `template_of` gives a marker id's own image (a reference that
// stays valid; it is called on this thread only). The markers are shared among the
// pool's threads.
void refine_marker_poses(Markers& markers, const cv::Mat& gray, const TagSizes& sizes,
                         const CameraIntrinsics& camera, const PoseRefineConfig& config,
                         const std::function<const MarkerTemplate&(int id)>& template_of,
                         BandPool& pool);

// What a detector node's params ask for: tag sizes and the camera when a pose is wanted
// (sizes stays empty when none is). Throws mxr::Error when a size comes without intrinsics.
void read_pose_request(const Params& params, std::optional<TagSizes>& sizes, CameraIntrinsics& camera);

}  // namespace mxr::marker
