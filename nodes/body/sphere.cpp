#include "nodes/body/sphere.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace mxr {

float median_disparity(const cv::Mat& disparity, cv::Rect window, std::vector<float>& scratch) {
  scratch.clear();
  window &= cv::Rect(0, 0, disparity.cols, disparity.rows);
  for (int y = window.y; y < window.y + window.height; ++y) {
    const float* row = disparity.ptr<float>(y);
    for (int x = window.x; x < window.x + window.width; ++x)
      if (std::isfinite(row[x]) && row[x] > 0) scratch.push_back(row[x]);
  }
  if (scratch.empty()) return std::numeric_limits<float>::quiet_NaN();
  const auto mid = scratch.begin() + static_cast<std::ptrdiff_t>(scratch.size() / 2);
  std::nth_element(scratch.begin(), mid, scratch.end());
  if (scratch.size() % 2 == 1) return *mid;
  // Even count: the mean of the two middle values (the lower one is the max below mid).
  const float lower = *std::max_element(scratch.begin(), mid);
  return 0.5f * (lower + *mid);
}

double depth_from_disparity(double d, const Pinhole& camera, const SphereOptions& options) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!(d > 0)) return kNaN;
  if (options.model == DepthModel::Thesis) return d < 255 ? options.k1 / (255 - d) + options.k2 : kNaN;
  return camera.fx * camera.baseline / d;
}

void bounding_spheres(const Blobs2d& blobs, const cv::Mat& disparity, const Pinhole& camera,
                      const SphereOptions& options, std::vector<float>& scratch,
                      Spheres3d& spheres) {
  spheres.clear();
  if (disparity.type() != CV_32FC1)
    throw Error("disparity must be float pixels (CV_32FC1), got type " +
                std::to_string(disparity.type()));
  for (int i = 0; i < static_cast<int>(blobs.size()); ++i) {
    const cv::Rect box = blobs[i].bbox;
    if (box.width <= 0 || box.height <= 0) continue;
    // The centred part of the box: its rim is more often background than object.
    const int w = std::max(1, static_cast<int>(std::lround(box.width * options.sample)));
    const int h = std::max(1, static_cast<int>(std::lround(box.height * options.sample)));
    const cv::Rect window(box.x + (box.width - w) / 2, box.y + (box.height - h) / 2, w, h);
    const double z = depth_from_disparity(median_disparity(disparity, window, scratch), camera,
                                          options);
    if (!std::isfinite(z) || z <= 0) continue;
    const double u = box.x + (box.width - 1) * 0.5, v = box.y + (box.height - 1) * 0.5;
    Sphere3d s;
    s.centre = {(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z};
    s.radius = 0.5 * std::max(box.width * z / camera.fx, box.height * z / camera.fy);
    s.blob = i;
    spheres.push_back(s);
  }
}

Pinhole pinhole_from_rig(const Rig& rig) {
  if (rig.P1.rows != 3 || rig.P1.cols != 4 || rig.P1.type() != CV_64F)
    throw Error("rig has no 3x4 CV_64F P1 (rectified left projection)");
  Pinhole p;
  p.fx = rig.P1.at<double>(0, 0);
  p.fy = rig.P1.at<double>(1, 1);
  p.cx = rig.P1.at<double>(0, 2);
  p.cy = rig.P1.at<double>(1, 2);
  p.baseline = rig.baseline();
  return p;
}

NodeSpec BoundingSphere::spec() {
  return NodeSpec("body.bounding_sphere",
                  "BoundingSphereExtractor: blobs + disparity -> 3D bounding spheres (thesis 4.2.5)")
      .input(kBlobs, "blobs2d", "2D bodies")
      .input(kDisparity, "disparity", "disparity of the left rectified image")
      .latest_input(kRig, "rig", "stereo calibration (K from P1, baseline); else the params")
      .output(kSpheres, "spheres3d", "bounding spheres in the left camera frame")
      .param(kDepthModel, DepthModel::Rig, "rig: Z = f B / d; thesis: Z = k1 / (255 - d) + k2 (eq. 4.2.5)")
      .param(kK1, 0.0, "thesis model K1")
      .param(kK2, 0.0, "thesis model K2")
      .unit("m")
      .param(kSample, 0.5, "centred fraction of the bbox sampled for disparity")
      .range(0.01, 1)
      .param(kFx, 0.0, "focal length x without a rig")
      .range(0, std::nullopt)
      .unit("px")
      .param(kFy, 0.0, "focal length y without a rig (0 = fx)")
      .range(0, std::nullopt)
      .unit("px")
      .param(kCx, 0.0, "principal point x without a rig")
      .unit("px")
      .param(kCy, 0.0, "principal point y without a rig")
      .unit("px")
      .param(kBaseline, 0.0, "stereo baseline without a rig")
      .range(0, std::nullopt)
      .unit("m")
      .rule(kK1, "depth_model 'thesis' needs k1 != 0", [](const Params& p) {
        return p.get(kDepthModel) == DepthModel::Thesis && p.get(kK1) == 0
                   ? std::string("depth_model 'thesis' needs k1 (fit it with calib.marker_depth); got k1 = 0")
                   : std::string();
      });
}

void BoundingSphere::open(const Params& params, OpenContext&) {
  options_.model = params.get(kDepthModel);
  options_.k1 = params.get(kK1);
  options_.k2 = params.get(kK2);
  options_.sample = params.get(kSample);
  params_camera_.fx = params.get(kFx);
  params_camera_.fy = params.get(kFy) > 0 ? params.get(kFy) : params_camera_.fx;
  params_camera_.cx = params.get(kCx);
  params_camera_.cy = params.get(kCy);
  params_camera_.baseline = params.get(kBaseline);
}

void BoundingSphere::process(Context& ctx) {
  const Rig* rig = ctx.get(kRig);
  const Pinhole camera = rig != nullptr ? pinhole_from_rig(*rig) : params_camera_;
  if (camera.fx <= 0)
    throw Error("no intrinsics: connect a rig or set fx (and fy, cx, cy) > 0");
  if (options_.model == DepthModel::Rig && camera.baseline <= 0)
    throw Error("depth_model 'rig' needs a baseline: connect a rig or set baseline > 0");
  Spheres3d spheres;
  bounding_spheres(ctx.in(kBlobs), ctx.in(kDisparity), camera, options_, scratch_, spheres);
  ctx.emit(kSpheres, std::move(spheres));
}

}  // namespace mxr
