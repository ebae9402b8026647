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

double depth_from_disparity(double d, const CameraModel& camera, double baseline,
                            const SphereOptions& options) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!(d > 0)) return kNaN;
  if (options.model == DepthModel::Thesis) return d < 255 ? options.k1 / (255 - d) + options.k2 : kNaN;
  return camera.fx() * baseline / d;
}

void bounding_spheres(const Blobs2d& blobs, const cv::Mat& disparity, const CameraModel& camera,
                      double baseline, const SphereOptions& options, std::vector<float>& scratch,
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
                                          baseline, options);
    if (!std::isfinite(z) || z <= 0) continue;
    // A sphere's silhouette edges are tangent planes: its centre lies on the ray at the
    // mean angle between opposite edges (not at the bbox's mean pixel, which perspective
    // pulls outwards), its angular radius is half their spread.
    const double left = std::atan((box.x - 0.5 - camera.cx()) / camera.fx());
    const double right = std::atan((box.x + box.width - 0.5 - camera.cx()) / camera.fx());
    const double top = std::atan((box.y - 0.5 - camera.cy()) / camera.fy());
    const double bottom = std::atan((box.y + box.height - 0.5 - camera.cy()) / camera.fy());
    const cv::Vec3d ray(std::tan(0.5 * (left + right)), std::tan(0.5 * (top + bottom)), 1);
    const double sin_radius = std::sin(0.5 * std::max(right - left, bottom - top));
    // The sampled surface is at range z |ray| along it; the centre `behind` radii further.
    const double range = z * cv::norm(ray) / std::max(1 - options.behind * sin_radius, 0.1);
    const cv::Vec3d centre = ray * (range / cv::norm(ray));
    Sphere3d s;
    s.centre = {centre[0], centre[1], centre[2]};
    s.radius = range * sin_radius;
    s.blob = i;
    spheres.push_back(s);
  }
}

double behind_surface(double sample) {
  // The front of a unit sphere over the window [-sample, sample]^2, sampled on a grid.
  std::vector<double> depths;
  constexpr int kSteps = 101;
  for (int i = 0; i < kSteps; ++i)
    for (int j = 0; j < kSteps; ++j) {
      const double x = sample * (2.0 * i / (kSteps - 1) - 1), y = sample * (2.0 * j / (kSteps - 1) - 1);
      if (x * x + y * y < 1) depths.push_back(std::sqrt(1 - x * x - y * y));
    }
  const auto mid = depths.begin() + static_cast<std::ptrdiff_t>(depths.size() / 2);
  std::nth_element(depths.begin(), mid, depths.end());
  return *mid;
}

NodeSpec BoundingSphere::spec() {
  NodeSpec s("body.bounding_sphere",
             "BoundingSphereExtractor: blobs + disparity -> 3D bounding spheres (thesis 4.2.5)");
  s.input(kBlobs, "blobs2d", "2D bodies")
      .input(kDisparity, "disparity", "disparity of the left rectified image")
      .latest_input(kRig, "rig", "stereo calibration: the rectified left camera (P1) and baseline")
      .output(kSpheres, "spheres3d", "bounding spheres in the left camera frame")
      .param(kDepthModel, DepthModel::Rig, "rig: Z = f B / d; thesis: Z = k1 / (255 - d) + k2 (eq. 4.2.5)")
      .param(kK1, 0.0, "thesis model K1")
      .param(kK2, 0.0, "thesis model K2")
      .unit("m")
      .param(kSample, 0.5, "centred fraction of the bbox sampled for disparity")
      .range(0.01, 1)
      .param(kCentre, Centre::Volume,
             "volume: behind the visible surface, as for a solid; surface: at the sampled surface")
      .param(kDepthRatio, 1.0, "volume: the body's depth along the view / its width (1 = a ball)")
      .range(0.05, 1)
      .rule(kK1, "depth_model 'thesis' needs k1 != 0", [](const Params& p) {
        return p.get(kDepthModel) == DepthModel::Thesis && p.get(kK1) == 0
                   ? std::string("depth_model 'thesis' needs k1 (fit it with calib.marker_depth); got k1 = 0")
                   : std::string();
      });
  Camera::declare(s)
      .param(kBaseline, 0.0, "stereo baseline, with the camera params (no rig)")
      .range(0, std::nullopt)
      .unit("m");
  return s;
}

SphereOptions BoundingSphere::options(const Params& params) {
  SphereOptions o;
  o.model = params.get(kDepthModel);
  o.k1 = params.get(kK1);
  o.k2 = params.get(kK2);
  o.sample = params.get(kSample);
  o.behind = params.get(kCentre) == Centre::Volume ? params.get(kDepthRatio) * behind_surface(o.sample) : 0;
  return o;
}

void BoundingSphere::open(const Params& params, OpenContext& ctx) {
  options_ = options(params);
  camera_.open(Camera::read(params), ctx, kRig.index, true);
  baseline_ = params.get(kBaseline);
  if (camera_.from_rig() && baseline_ > 0)
    throw Error("give the baseline once: the 'rig' input is connected, so drop the 'baseline' param");
  if (!camera_.from_rig() && options_.model == DepthModel::Rig && baseline_ <= 0)
    throw Error("depth_model 'rig' needs a baseline: connect a rig or set baseline > 0");
}

void BoundingSphere::process(Context& ctx) {
  const Rig* rig = ctx.get(kRig);
  const CameraModel& camera = *camera_.get(rig);
  const double baseline = rig != nullptr ? rig->baseline() : baseline_;
  if (options_.model == DepthModel::Rig && baseline <= 0)
    throw Error("depth_model 'rig' needs a baseline, and the rig's P2 gives none");
  Spheres3d spheres;
  bounding_spheres(ctx.in(kBlobs), ctx.in(kDisparity), camera, baseline, options_, scratch_, spheres);
  ctx.emit(kSpheres, std::move(spheres));
}

}  // namespace mxr
