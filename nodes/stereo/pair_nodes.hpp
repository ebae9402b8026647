// stereo.pair and stereo.split: a stereo stream from two cameras or from one camera that
// puts both views in each frame (pair.hpp has the algorithms).
//
//   cam_l.image -> pair.left   pair.left  -> rectify.left      cam.image -> split.image
//   cam_r.image -> pair.right  pair.right -> rectify.right     split.left/right -> rectify
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "nodes/stereo/pair.hpp"
#include "runtime/log.hpp"
#include "runtime/node.hpp"

namespace mxr::stereo {

// The pixel format both nodes pass through: their outputs' port type.
enum class StereoFormat { Bgr8, Gray8 };

// stereo.pair: two image streams -> left/right pairs by nearest capture time within `slop`.
//   inputs  left, right  image (newest first: each packet is taken as it arrives)
//   outputs left, right  image.bgr8 or image.gray8 (`format`): one seq per pair, 0, 1, ...;
//                        both carry the earlier of the two capture times
//   params  slop (ms), min_interval (ms, lower bound on a camera's frame interval: lets a
//           pair go out before the next frame arrives), queue_size, format
// Frames that find no partner are dropped and counted, per side and reason, logged at close.
class PairNode : public NodeBase<PairNode> {
 public:
  static inline const Param<double> kSlop{"slop"};
  static inline const Param<double> kMinInterval{"min_interval"};
  static inline const Param<int> kQueueSize{"queue_size"};
  static inline const Param<StereoFormat> kFormat{"format",
                                                  {{"bgr8", StereoFormat::Bgr8}, {"gray8", StereoFormat::Gray8}}};
  static constexpr In<cv::Mat> kLeft{0, "left"};
  static constexpr In<cv::Mat> kRight{1, "right"};
  static constexpr Out<cv::Mat> kLeftOut{0, "left"};
  static constexpr Out<cv::Mat> kRightOut{1, "right"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

 private:
  using Pairer = ApproximatePairer<Packet>;
  void emit(Context& ctx);

  std::unique_ptr<Pairer> pairer_;
  StereoFormat format_ = StereoFormat::Bgr8;
  double slop_ms_ = 0;
  std::array<std::int64_t, 2> last_seq_{-1, -1};  // the newest packet taken per side
  std::array<std::int64_t, 2> missed_{};          // packets replaced before this node saw them
  std::vector<Pairer::Pair> ready_;
  std::int64_t next_seq_ = 0;
  WarnOnce dropped_{"a frame dropped: no partner within slop, or a closer frame took it"};
  WarnOnce missed_warn_{"input packets replaced before the pair took them"};
};

// stereo.split: one frame holding both views (side by side, or top and bottom) -> left,
// right, as views into the frame (no pixels copied).
//   inputs  image  image   outputs left, right  image.bgr8 or image.gray8 (`format`)
//   params  layout (side_by_side | top_bottom), format
class SplitNode : public NodeBase<SplitNode> {
 public:
  static inline const Param<StereoLayout> kLayout{
      "layout", {{"side_by_side", StereoLayout::SideBySide}, {"top_bottom", StereoLayout::TopBottom}}};
  static inline const Param<StereoFormat> kFormat{"format",
                                                  {{"bgr8", StereoFormat::Bgr8}, {"gray8", StereoFormat::Gray8}}};
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr Out<cv::Mat> kLeft{0, "left"};
  static constexpr Out<cv::Mat> kRight{1, "right"};
  static NodeSpec spec();
  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  StereoLayout layout_ = StereoLayout::SideBySide;
  StereoFormat format_ = StereoFormat::Bgr8;
};

}  // namespace mxr::stereo
