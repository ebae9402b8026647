#include <opencv2/imgproc.hpp>

#include "nodes/stereo/nodes.hpp"
#include "nodes/stereo/rig_io.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

NodeSpec RectifyNode::spec() {
  return NodeSpec("stereo.rectify", "Undistorts and row-aligns a stereo pair with a rig file (thesis 2.5.7)")
      .input(kLeft, "image.bgr8", "left camera image")
      .input(kRight, "image.bgr8", "right camera image, same instant")
      .output(kLeftOut, "image.bgr8", "rectified left image")
      .output(kRightOut, "image.bgr8", "rectified right image, rows aligned with the left")
      .output(kRig, "rig", "the rig, for stereo.depth and 3D picking")
      .required(kRigFile, "rig file written by stereo.calibrate (.yml / .xml)")
      .param(kInterpolation, Interpolation::Linear, "remap interpolation");
}

void RectifyNode::open(const Params& p, OpenContext&) {
  rig_ = load_rig(p.get(kRigFile));
  interpolation_ = static_cast<int>(p.get(kInterpolation));
}

void RectifyNode::process(Context& ctx) {
  const cv::Mat &left = ctx.in(kLeft), &right = ctx.in(kRight);
  for (const cv::Mat* m : {&left, &right})
    if (m->size() != rig_.image_size)
      throw Error("image is " + std::to_string(m->cols) + "x" + std::to_string(m->rows) +
                  " but the rig was calibrated at " + std::to_string(rig_.image_size.width) + "x" +
                  std::to_string(rig_.image_size.height));
  cv::Mat l = pool_.acquire(left.size(), left.type()), r = pool_.acquire(right.size(), right.type());
  cv::remap(left, l, rig_.map1x, rig_.map1y, interpolation_);
  cv::remap(right, r, rig_.map2x, rig_.map2y, interpolation_);
  ctx.emit(kLeftOut, std::move(l));
  ctx.emit(kRightOut, std::move(r));
  ctx.emit(kRig, rig_);
}

}  // namespace mxr::stereo
