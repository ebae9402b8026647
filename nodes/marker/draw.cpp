#include "nodes/marker/draw.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "nodes/marker/image_input.hpp"

namespace mxr::marker {

namespace {
// cv::line and friends take integer points; 4 fractional bits keep sub-pixel placement.
constexpr int kShift = 4;
cv::Point fixed(cv::Point2f p) { return cv::Point(cvRound(p.x * 16), cvRound(p.y * 16)); }
}  // namespace

void draw_markers(cv::Mat& bgr, const Markers& markers, const CameraModel* camera,
                  double axis_length, int thickness) {
  const cv::Scalar green(0, 255, 0), red(0, 0, 255), blue(255, 0, 0);
  for (const Marker& m : markers) {
    for (int i = 0; i < 4; ++i)
      cv::line(bgr, fixed(m.corners[i]), fixed(m.corners[(i + 1) % 4]), green, thickness,
               cv::LINE_AA, kShift);
    cv::Point2f c0 = m.corners[0], half(3.0f + thickness, 3.0f + thickness);
    cv::rectangle(bgr, fixed(c0 - half), fixed(c0 + half), red, thickness, cv::LINE_AA, kShift);

    if (m.has_pose && camera && axis_length > 0) {
      std::vector<cv::Point3d> axes{{0, 0, 0}, {axis_length, 0, 0}, {0, axis_length, 0}, {0, 0, axis_length}};
      std::vector<cv::Point2d> px;
      cv::Vec3d rvec;
      cv::Rodrigues(m.rotation, rvec);
      cv::projectPoints(axes, rvec, m.translation, cv::Mat(camera->K), camera->D, px);
      const cv::Scalar colours[3] = {red, green, blue};
      for (int a = 0; a < 3; ++a)
        cv::line(bgr, fixed(cv::Point2f(px[0])), fixed(cv::Point2f(px[a + 1])), colours[a],
                 thickness, cv::LINE_AA, kShift);
    }

    std::string label = std::to_string(m.id);
    int baseline = 0;
    cv::Size text = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.6, thickness, &baseline);
    cv::Point at(cvRound(m.centre.x) - text.width / 2, cvRound(m.centre.y) + text.height / 2);
    cv::putText(bgr, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), thickness + 2, cv::LINE_AA);
    cv::putText(bgr, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), thickness, cv::LINE_AA);
  }
}

NodeSpec DrawNode::spec() {
  NodeSpec s("marker.draw", "Draws markers (outline, first corner, id, pose axes) over their image");
  s.input(kImage, "image", "image.gray8 or image.bgr8 the markers were found in")
      .input(kMarkers, "markers", "markers to draw")
      .latest_input(kRig, "rig", "the camera for the axes: the rig's rectified left one")
      .output(kOut, "image.bgr8", "copy of the image with the markers drawn")
      .param(kAxisLength, 0.05, "length of the drawn pose axes (0 = none)")
      .range(0, std::nullopt)
      .unit("m")
      .param(kThickness, 2, "line thickness")
      .range(1, 20)
      .unit("px");
  return Camera::declare(s);
}

void DrawNode::open(const Params& params, OpenContext& ctx) {
  camera_.open(Camera::read(params), ctx, kRig.index, false);
  axis_length_ = params.get(kAxisLength);
  thickness_ = params.get(kThickness);
}

void DrawNode::process(Context& ctx) {
  const cv::Mat& image = gray_or_bgr_input(ctx, kImage);
  cv::Mat out;
  if (image.channels() == 1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else
    out = image.clone();
  draw_markers(out, ctx.in(kMarkers), camera_.get(ctx.get(kRig)), axis_length_, thickness_);
  ctx.emit(kOut, std::move(out));
}

}  // namespace mxr::marker
