// The stereo area's nodes (thesis 2.5, 4.3): calibration, rectification, block matching
// (mxr's own and OpenCV's), depth and a colour view of disparity. Each wraps a pure
// algorithm from the headers beside this one.
//
//   cam.left/right -> stereo.rectify -> stereo.block_match -> stereo.depth
//                          \-- rig --------------------------------/
//
// Matchers share their param names (num_disparities, min_disparity, block_size,
// prefilter_cap, uniqueness_ratio, speckle_window, speckle_range, lr_check) and output
// `disparity`: float px of the left view, the left pixel (x, y) matching the right pixel
// (x - d, y), NaN where there is no result.
#pragma once

#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "nodes/camera_model.hpp"
#include "nodes/mat_pool.hpp"
#include "nodes/stereo/block_match.hpp"
#include "nodes/stereo/calibrate.hpp"
#include "nodes/stereo/sgm.hpp"
#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr::stereo {

// mxr's own matchers match grey images: the node turns BGR to grey and hands the matcher
// a pooled output buffer.
template <class Matcher>
class GreyMatcherNode : public Node {
 public:
  static constexpr In<cv::Mat> kLeft{0, "left"};
  static constexpr In<cv::Mat> kRight{1, "right"};
  static constexpr Out<cv::Mat> kDisparity{0, "disparity"};
  void process(Context& ctx) override;

 protected:
  std::unique_ptr<Matcher> matcher_;

 private:
  cv::Mat left_grey_, right_grey_;
  MatPool pool_;
};

// stereo.block_match: mxr's SAD block matcher (block_match.hpp gives the params).
class BlockMatchNode : public GreyMatcherNode<BlockMatcher> {
 public:
  static NodeSpec spec();
  // The matcher's params as a node's validated params give them.
  static BlockMatchParams options(const Params& params);
  void open(const Params& params, OpenContext& ctx) override;
};

// stereo.sgm: mxr's semi-global matcher (sgm.hpp gives the params).
class SgmNode : public GreyMatcherNode<SemiGlobalMatcher> {
 public:
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
};

// stereo.opencv_bm: cv::StereoBM, for comparison (prefilter normalized_response | xsobel).
class OpenCvBmNode : public Node {
 public:
  static constexpr In<cv::Mat> kLeft{0, "left"};
  static constexpr In<cv::Mat> kRight{1, "right"};
  static constexpr Out<cv::Mat> kDisparity{0, "disparity"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  cv::Ptr<cv::StereoBM> bm_;
  cv::Mat left_grey_, right_grey_, fixed_;
  MatPool pool_;
};

// stereo.opencv_sgbm: cv::StereoSGBM (Hirschmueller's semi-global matching, OpenCV's
// variant), on the BGR images.
class OpenCvSgbmNode : public Node {
 public:
  static constexpr In<cv::Mat> kLeft{0, "left"};
  static constexpr In<cv::Mat> kRight{1, "right"};
  static constexpr Out<cv::Mat> kDisparity{0, "disparity"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  cv::Ptr<cv::StereoSGBM> sgbm_;
  cv::Mat fixed_;
  MatPool pool_;
};

// stereo.rectify: rig file -> undistorted, row-aligned pair (thesis 2.5.7); the rig is
// emitted with every pair for downstream nodes.
//   inputs  left, right  image.bgr8 (the rig's image size)
//   outputs left, right  image.bgr8 rectified; rig  rig
//   params  rig (YAML / XML file from stereo.calibrate), interpolation (linear | nearest)
class RectifyNode : public NodeBase<RectifyNode> {
 public:
  enum class Interpolation { Linear = cv::INTER_LINEAR, Nearest = cv::INTER_NEAREST };
  static inline const Param<InputPath> kRigFile{"rig"};
  static inline const Param<Interpolation> kInterpolation{
      "interpolation", {{"linear", Interpolation::Linear}, {"nearest", Interpolation::Nearest}}};
  static constexpr In<cv::Mat> kLeft{0, "left"};
  static constexpr In<cv::Mat> kRight{1, "right"};
  static constexpr Out<cv::Mat> kLeftOut{0, "left"};
  static constexpr Out<cv::Mat> kRightOut{1, "right"};
  static constexpr Out<Rig> kRig{2, "rig"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  Rig rig_;
  int interpolation_ = 1;
  MatPool pool_;
};

// stereo.calibrate: chessboard stereo calibration (thesis 2.4.7, 2.5.6).
//   inputs  left, right  image.bgr8 views of the board, same instant
//   outputs rig  rig, once, at end of stream
//   params  board [cols, rows] inner corners, square (m), min_views, max_view_error (px:
//           views fitting worse are dropped and the rig solved again), alpha (stereoRectify
//           free scaling: 0 = only valid pixels, 1 = all source pixels, -1 = OpenCV's
//           default), path (rig file, .yml / .yaml / .xml), report (JSON: RMS, per-view
//           errors, row alignment; "" = none)
class CalibrateNode : public NodeBase<CalibrateNode> {
 public:
  static inline const Param<std::vector<int>> kBoard{"board"};
  static inline const Param<double> kSquare{"square"}, kMaxViewError{"max_view_error"}, kAlpha{"alpha"};
  static inline const Param<int> kMinViews{"min_views"};
  static inline const Param<OutputPath> kPath{"path"}, kReport{"report"};
  static constexpr In<cv::Mat> kLeft{0, "left"};
  static constexpr In<cv::Mat> kRight{1, "right"};
  static constexpr Out<Rig> kRig{0, "rig"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

 private:
  CalibrationSettings settings_;
  ChessboardViews views_;
  std::string out_, report_;
  cv::Mat left_grey_, right_grey_;
};

// stereo.depth: disparity + rig -> depth Z = f B / d through the rig's Q (thesis eq. 2.5.8)
// and, with `points`, the 3D point of every pixel (OpenCV camera frame of the rectified
// left camera, metres).
//   inputs  disparity; rig (latest)
//   outputs depth  depth (NaN where the disparity is NaN or <= min_disparity);
//           points points3d (only when `points` is true)
class DepthNode : public NodeBase<DepthNode> {
 public:
  using Camera = CameraParams<DepthNode>;
  static inline const Param<double> kMinDisparity{"min_disparity"}, kBaseline{"baseline"};
  static inline const Param<bool> kEmitPoints{"points"};
  static constexpr In<cv::Mat> kDisparity{0, "disparity"};
  static constexpr In<Rig> kRig{1, "rig"};
  static constexpr Out<cv::Mat> kDepth{0, "depth"};
  static constexpr Out<cv::Mat> kPoints{1, "points"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  CameraInput camera_;
  cv::Mat params_Q_;  // Q of the camera params and baseline (without a rig)
  bool points_ = false;
  double min_disparity_ = 0;
  MatPool depth_pool_, points_pool_;
};

// stereo.colorize: disparity -> colour-mapped BGR image for viewing; NaN is black.
//   params  min_disparity, max_disparity (0 = this frame's largest), colormap
class ColorizeNode : public NodeBase<ColorizeNode> {
 public:
  static inline const Param<double> kMin{"min_disparity"}, kMax{"max_disparity"};
  static inline const Param<std::string> kColormap{"colormap"};
  static constexpr In<cv::Mat> kDisparity{0, "disparity"};
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  double min_ = 0, max_ = 0;
  int colormap_ = cv::COLORMAP_JET;
  cv::Mat scaled_, valid_;
  MatPool pool_;
};

}  // namespace mxr::stereo
