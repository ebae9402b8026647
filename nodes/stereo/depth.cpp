#include "nodes/stereo/depth.hpp"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "nodes/stereo/nodes.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

void depth_from_disparity(const cv::Mat& disparity, const cv::Mat& Q, double min_disparity,
                          cv::Mat& depth, cv::Mat* points) {
  if (disparity.type() != CV_32FC1) throw Error("depth needs a float disparity map (CV_32FC1)");
  if (Q.rows != 4 || Q.cols != 4) throw Error("depth needs the rig's 4x4 Q matrix");
  cv::Matx44d q;
  Q.convertTo(cv::Mat(4, 4, CV_64F, q.val), CV_64F);
  depth.create(disparity.size(), CV_32FC1);
  if (points) points->create(disparity.size(), CV_32FC3);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // [X Y Z W]^T = Q [x y d 1]^T; Bouguet's Q has zeros where only W depends on d.
  for (int y = 0; y < disparity.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    float* z = depth.ptr<float>(y);
    cv::Vec3f* p = points ? points->ptr<cv::Vec3f>(y) : nullptr;
    for (int x = 0; x < disparity.cols; ++x) {
      const double w = q(3, 0) * x + q(3, 1) * y + q(3, 2) * d[x] + q(3, 3);
      const double Z = (q(2, 0) * x + q(2, 1) * y + q(2, 2) * d[x] + q(2, 3)) / w;
      const bool ok = d[x] > min_disparity && Z > 0;  // false for NaN too
      z[x] = ok ? static_cast<float>(Z) : nan;
      if (p) {
        p[x] = ok ? cv::Vec3f(static_cast<float>((q(0, 0) * x + q(0, 1) * y + q(0, 2) * d[x] + q(0, 3)) / w),
                              static_cast<float>((q(1, 0) * x + q(1, 1) * y + q(1, 2) * d[x] + q(1, 3)) / w),
                              static_cast<float>(Z))
                  : cv::Vec3f(nan, nan, nan);
      }
    }
  }
}

cv::Mat q_matrix(const CameraModel& camera, double baseline) {
  // Z = f B / d; X = (x - cx) Z / f; Y = (y - cy) Z / f.
  return (cv::Mat_<double>(4, 4) << 1, 0, 0, -camera.cx(), 0, 1, 0, -camera.cy(), 0, 0, 0,
          camera.fx(), 0, 0, 1 / baseline, 0);
}

void colorize_disparity(const cv::Mat& disparity, double lo, double hi, int colormap,
                        cv::Mat& scaled, cv::Mat& valid, cv::Mat& out) {
  if (disparity.type() != CV_32FC1) throw Error("colorize needs a float disparity map (CV_32FC1)");
  cv::compare(disparity, disparity, valid, cv::CMP_EQ);  // false for NaN
  if (hi <= lo) {
    double top = lo;
    cv::minMaxLoc(disparity, nullptr, &top, nullptr, nullptr, valid);
    hi = top > lo ? top : lo + 1;
  }
  disparity.convertTo(scaled, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
  cv::applyColorMap(scaled, out, colormap);
  out.setTo(cv::Scalar::all(0), ~valid);
}

NodeSpec DepthNode::spec() {
  NodeSpec s("stereo.depth", "Disparity + rig -> depth Z = f B / d (thesis 2.5.5) and 3D points");
  s.input(kDisparity, "disparity", "left-view disparity, float px")
      .latest_input(kRig, "rig", "the rig the disparity was computed in (stereo.rectify.rig); its Q")
      .output(kDepth, "depth", "depth along z, metres, NaN = unknown")
      .output(kPoints, "points3d", "3D point per pixel, metres (only when points = true)")
      .param(kMinDisparity, 0.0,
             "disparities at or below this give no depth (0: points at infinity)")
      .unit("px")
      .param(kEmitPoints, false, "also emit the 3D points");
  Camera::declare(s)
      .param(kBaseline, 0.0, "stereo baseline, with the camera params (no rig)")
      .range(0, std::nullopt)
      .unit("m");
  return s;
}

void DepthNode::open(const Params& p, OpenContext& ctx) {
  min_disparity_ = p.get(kMinDisparity);
  points_ = p.get(kEmitPoints);
  camera_.open(Camera::read(p), ctx, kRig.index, true);
  const double baseline = p.get(kBaseline);
  if (camera_.from_rig() && baseline > 0)
    throw Error("give the baseline once: the 'rig' input is connected, so drop the 'baseline' param");
  if (!camera_.from_rig()) {
    if (baseline <= 0) throw Error("the camera params need a baseline > 0 (or connect a rig)");
    params_Q_ = q_matrix(*camera_.fixed(), baseline);
  }
}

void DepthNode::process(Context& ctx) {
  const cv::Mat& disparity = ctx.in(kDisparity);
  const Rig* rig = ctx.get(kRig);
  const CameraModel& camera = *camera_.get(rig);
  if (camera.size.area() > 0 && camera.size != disparity.size())
    throw Error("disparity is " + std::to_string(disparity.cols) + "x" + std::to_string(disparity.rows) +
                " but the " + (rig != nullptr ? "rig" : "camera file") + " is for " +
                std::to_string(camera.size.width) + "x" + std::to_string(camera.size.height));
  const cv::Mat& Q = rig != nullptr ? rig->Q : params_Q_;
  cv::Mat depth = depth_pool_.acquire(disparity.size(), CV_32FC1);
  if (points_) {
    cv::Mat points = points_pool_.acquire(disparity.size(), CV_32FC3);
    depth_from_disparity(disparity, Q, min_disparity_, depth, &points);
    ctx.emit(kPoints, std::move(points));
  } else {
    depth_from_disparity(disparity, Q, min_disparity_, depth);
  }
  ctx.emit(kDepth, std::move(depth));
}

namespace {
const std::vector<std::string> kColormaps = {"jet", "turbo", "bone", "hot", "inferno"};
}

NodeSpec ColorizeNode::spec() {
  return NodeSpec("stereo.colorize", "Disparity -> colour-mapped BGR image for viewing")
      .input(kDisparity, "disparity", "disparity, float px")
      .output(kImage, "image.bgr8", "colour view; black where the disparity is unknown")
      .param(kMin, 0.0, "disparity drawn with the map's first colour")
      .unit("px")
      .param(kMax, 0.0,
             "disparity drawn with the map's last colour (<= min: each frame's largest)")
      .unit("px")
      .param(kColormap, "jet", "OpenCV colour map")
      .choices(kColormaps);
}

void ColorizeNode::open(const Params& p, OpenContext&) {
  min_ = p.get(kMin);
  max_ = p.get(kMax);
  const std::string name = p.get(kColormap);
  colormap_ = name == "turbo"     ? cv::COLORMAP_TURBO
              : name == "bone"    ? cv::COLORMAP_BONE
              : name == "hot"     ? cv::COLORMAP_HOT
              : name == "inferno" ? cv::COLORMAP_INFERNO
                                  : cv::COLORMAP_JET;
}

void ColorizeNode::process(Context& ctx) {
  const cv::Mat& disparity = ctx.in(kDisparity);
  cv::Mat image = pool_.acquire(disparity.size(), CV_8UC3);
  colorize_disparity(disparity, min_, max_, colormap_, scaled_, valid_, image);
  ctx.emit(kImage, std::move(image));
}

}  // namespace mxr::stereo
