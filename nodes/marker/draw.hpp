// marker.draw: markers drawn over their image, for looking at results.
//
//   inputs:  image    image: image.gray8 or image.bgr8
//            markers  markers
//            rig      rig, optional (newest): the camera for the axes (rectified left, P1)
//   outputs: image    image.bgr8: a copy with each marker's outline (green), its first
//                     corner (red square: top-left in marker order), id (and family) at
//                     the centre, and for markers with a pose the marker frame's axes
//                     (x red, y green, z blue; z points into the marker)
//   params:  axis_length (m), thickness (px), camera or fx, fy, cx, cy, dist (for axes,
//            without a rig; without any intrinsics no axes are drawn)
//
//   {"id": "show", "type": "marker.draw", "params": {"axis_length": 0.08, "fx": 600, "fy": 600, "cx": 320, "cy": 240}}
//
// Allocates the output image per frame (a debugging view, not a hot path).
#pragma once

#include "nodes/marker/pose_params.hpp"

namespace mxr::marker {

// Draws `markers` into `bgr` (CV_8UC3) in place. Axes need `camera`.
void draw_markers(cv::Mat& bgr, const Markers& markers, const CameraModel* camera,
                  double axis_length, int thickness);

class DrawNode : public NodeBase<DrawNode> {
 public:
  using Camera = DistortedCameraParams<DrawNode>;
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr In<Markers> kMarkers{1, "markers"};
  static constexpr In<Rig> kRig{2, "rig"};
  static constexpr Out<cv::Mat> kOut{0, "image"};
  static inline const Param<double> kAxisLength{"axis_length"};
  static inline const Param<int> kThickness{"thickness"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  CameraInput camera_;
  double axis_length_ = 0.05;
  int thickness_ = 2;
};

}  // namespace mxr::marker
