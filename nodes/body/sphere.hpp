// body.bounding_sphere: BoundingSphereExtractor (thesis 4.2.5, 3D picking eqs. 4.2.8-4.2.11).
//
//   inputs:  blobs      blobs2d, from body.bounding_box / bounding_ellipse
//            disparity  disparity (left camera, rectified), same seq as blobs
//            rig        rig, optional, newest used: K from P1, baseline from P2
//   outputs: spheres    spheres3d, one per blob with valid disparity (Sphere3d::blob says
//                       which); blobs without valid disparity are left out
//   params:  depth_model  rig (Z = f B / d) or thesis (Z = k1 / (255 - d) + k2, eq. 4.2.5,
//                         k1 k2 fitted by calib.marker_depth)
//            k1, k2       thesis model constants
//            sample       fraction of the bbox (centred) whose disparities are sampled
//            fx, fy, cx, cy, baseline  intrinsics (px) and baseline (m) when no rig is
//                         connected
//
//   {"id": "hand3d", "type": "body.bounding_sphere", "params": {"depth_model": "rig"}}
//
// The depth is the median of the valid (finite, > 0) disparities in the sampled window,
// so one bad pixel cannot move it. The thesis's Direct3D picking becomes the pinhole
// model: the bbox centre (u, v) back-projects to X = (u - cx) Z / fx, Y = (v - cy) Z / fy
// at that depth, and the radius is the bbox's larger half-extent at that depth.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

struct Pinhole {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double baseline = 0;  // metres
};

enum class DepthModel { Rig, Thesis };

struct SphereOptions {
  DepthModel model = DepthModel::Rig;
  double k1 = 0, k2 = 0;
  double sample = 0.5;
};

// Median of the valid disparities inside `window`, NaN when there are none. `scratch`
// holds the samples between calls.
float median_disparity(const cv::Mat& disparity, cv::Rect window, std::vector<float>& scratch);

// Depth in metres of disparity d: NaN where the model has none (d <= 0, d >= 255 thesis).
double depth_from_disparity(double d, const Pinhole& camera, const SphereOptions& options);

// One sphere per blob whose sampled disparity is valid.
void bounding_spheres(const Blobs2d& blobs, const cv::Mat& disparity, const Pinhole& camera,
                      const SphereOptions& options, std::vector<float>& scratch,
                      Spheres3d& spheres);

// The rectified left camera of a rig: K from P1, baseline from P2.
Pinhole pinhole_from_rig(const Rig& rig);

class BoundingSphere : public NodeBase<BoundingSphere> {
 public:
  static constexpr In<Blobs2d> kBlobs{0, "blobs"};
  static constexpr In<cv::Mat> kDisparity{1, "disparity"};
  static constexpr In<Rig> kRig{2, "rig"};
  static constexpr Out<Spheres3d> kSpheres{0, "spheres"};
  static inline const Param<DepthModel> kDepthModel{"depth_model", {{"rig", DepthModel::Rig}, {"thesis", DepthModel::Thesis}}};
  static inline const Param<double> kK1{"k1"}, kK2{"k2"}, kSample{"sample"}, kFx{"fx"}, kFy{"fy"}, kCx{"cx"},
      kCy{"cy"}, kBaseline{"baseline"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  SphereOptions options_;
  Pinhole params_camera_;
  std::vector<float> scratch_;
};

}  // namespace mxr
