// body.bounding_sphere: BoundingSphereExtractor (thesis 4.2.5, 3D picking eqs. 4.2.8-4.2.11).
//
//   inputs:  blobs      blobs2d, from body.bounding_box / bounding_ellipse
//            disparity  disparity (left camera, rectified), same seq as blobs
//            rig        rig, optional, newest used: the rectified left camera (P1) and
//                       the baseline (P2)
//   outputs: spheres    spheres3d, one per blob with valid disparity (Sphere3d::blob says
//                       which); blobs without valid disparity are left out
//   params:  depth_model  rig (Z = f B / d) or thesis (Z = k1 / (255 - d) + k2, eq. 4.2.5,
//                         k1 k2 fitted by calib.marker_depth)
//            k1, k2       thesis model constants
//            sample       fraction of the bbox (centred) whose disparities are sampled
//            centre       volume (the sphere stands for the body's volume: its centre lies
//                         behind the visible surface along the viewing ray) or surface
//                         (at the sampled surface, as the thesis did)
//            depth_ratio  volume: the body's depth along the view as a fraction of its
//                         width (1 = a ball; a loosely closed hand is about 0.6)
//            camera or fx, fy, cx, cy, and baseline (m): the camera when no rig is
//                         connected (nodes/camera_model.hpp)
//
//   {"id": "hand3d", "type": "body.bounding_sphere", "params": {"depth_model": "rig"}}
//
// The surface depth is the median of the valid (finite, > 0) disparities in the sampled
// window, so one bad pixel cannot move it. The thesis's Direct3D picking becomes the
// pinhole model: the bbox's edges are the sphere's tangent planes, so its centre lies on
// the ray at the mean angle of opposite edges and its angular radius is half their larger
// spread; the sampled surface fixes the range along that ray. With centre = volume the
// centre lies further along the ray by the distance at which a solid of that radius
// (scaled by depth_ratio) shows its sampled surface: the median front depth of a unit
// sphere over the same window.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "nodes/camera_model.hpp"
#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

enum class DepthModel { Rig, Thesis };

struct SphereOptions {
  DepthModel model = DepthModel::Rig;
  double k1 = 0, k2 = 0;
  double sample = 0.5;
  // How far behind the sampled surface the centre lies, in sphere radii along the ray
  // (0: at the surface). behind_surface() gives it for a solid seen through the window.
  double behind = 0;
};

// The median front depth, in radii in front of the centre, of a unit sphere seen over
// the centred fraction `sample` of its bbox: how far behind the sampled surface a solid
// sphere's centre lies (0.915 for sample 0.5).
double behind_surface(double sample);

// Median of the valid disparities inside `window`, NaN when there are none. `scratch`
// holds the samples between calls.
float median_disparity(const cv::Mat& disparity, cv::Rect window, std::vector<float>& scratch);

// Depth in metres of disparity d: NaN where the model has none (d <= 0, d >= 255 thesis).
// `camera` is the rectified left camera, `baseline` (m) the rig's.
double depth_from_disparity(double d, const CameraModel& camera, double baseline,
                            const SphereOptions& options);

// One sphere per blob whose sampled disparity is valid.
void bounding_spheres(const Blobs2d& blobs, const cv::Mat& disparity, const CameraModel& camera,
                      double baseline, const SphereOptions& options, std::vector<float>& scratch,
                      Spheres3d& spheres);

class BoundingSphere : public NodeBase<BoundingSphere> {
 public:
  using Camera = CameraParams<BoundingSphere>;
  enum class Centre { Volume, Surface };
  static constexpr In<Blobs2d> kBlobs{0, "blobs"};
  static constexpr In<cv::Mat> kDisparity{1, "disparity"};
  static constexpr In<Rig> kRig{2, "rig"};
  static constexpr Out<Spheres3d> kSpheres{0, "spheres"};
  static inline const Param<DepthModel> kDepthModel{"depth_model", {{"rig", DepthModel::Rig}, {"thesis", DepthModel::Thesis}}};
  static inline const Param<double> kK1{"k1"}, kK2{"k2"}, kSample{"sample"}, kDepthRatio{"depth_ratio"},
      kBaseline{"baseline"};
  static inline const Param<Centre> kCentre{"centre", {{"volume", Centre::Volume}, {"surface", Centre::Surface}}};
  static NodeSpec spec();
  // The spheres' options as a node's validated params give them.
  static SphereOptions options(const Params& params);

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  SphereOptions options_;
  CameraInput camera_;
  double baseline_ = 0;  // the params' (without a rig)
  std::vector<float> scratch_;
};

}  // namespace mxr
