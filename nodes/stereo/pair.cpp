#include <algorithm>
#include <map>
#include <opencv2/core.hpp>
#include <string>

#include "nodes/stereo/pair.hpp"
#include "nodes/stereo/pair_nodes.hpp"

namespace mxr::stereo {

std::pair<cv::Mat, cv::Mat> split_stereo(const cv::Mat& frame, StereoLayout layout) {
  auto size = [&] { return std::to_string(frame.cols) + "x" + std::to_string(frame.rows); };
  if (frame.empty()) throw Error("the frame to split is empty");
  if (layout == StereoLayout::SideBySide) {
    if (frame.cols % 2 != 0)
      throw Error("a side_by_side frame needs an even width to split into two views, got " + size());
    int w = frame.cols / 2;
    return {frame.colRange(0, w), frame.colRange(w, frame.cols)};
  }
  if (frame.rows % 2 != 0)
    throw Error("a top_bottom frame needs an even height to split into two views, got " + size());
  int h = frame.rows / 2;
  return {frame.rowRange(0, h), frame.rowRange(h, frame.rows)};
}

namespace {

const std::map<std::string, std::string> kFormatTypes = {{"bgr8", "image.bgr8"}, {"gray8", "image.gray8"}};

const char* format_name(StereoFormat f) { return f == StereoFormat::Bgr8 ? "bgr8" : "gray8"; }
int format_cv_type(StereoFormat f) { return f == StereoFormat::Bgr8 ? CV_8UC3 : CV_8UC1; }

// At open: an input already typed bgr8 or gray8 by the graph must match `format`; a plain
// `image` may be either and is checked on each frame.
void check_input_type(const OpenContext& ctx, int index, const char* port, StereoFormat format) {
  std::string resolved = ctx.input_type(index);
  if (resolved.empty() || resolved == "image") return;
  std::string want = kFormatTypes.at(format_name(format));
  for (std::string t = resolved; !t.empty();) {
    if (t == want) return;
    const PortType* type = ctx.port_type(t);
    t = type ? type->parent : "";
  }
  throw Error(std::string("input '") + port + "' receives " + resolved + " but format is " + format_name(format) +
              " (" + want + "): set format to match the source");
}

void check_frame(const cv::Mat& m, const char* port, StereoFormat format) {
  if (m.type() == format_cv_type(format)) return;
  throw Error(std::string(port) + ": format " + format_name(format) + " expects " +
              cv::typeToString(format_cv_type(format)) + ", got " + cv::typeToString(m.type()) + " (" +
              std::to_string(m.cols) + "x" + std::to_string(m.rows) + ")");
}

constexpr Nanos kNanosPerMs = 1'000'000;

}  // namespace

NodeSpec PairNode::spec() {
  NodeSpec s("stereo.pair", "Pairs two camera streams into left/right by nearest capture time (approximate sync)");
  s.latest_input(kLeft, "image", "left camera frames, in capture order")
      .latest_input(kRight, "image", "right camera frames, in capture order")
      .param(kSlop, 10.0, "the most a pair's capture times may differ").range(0, 10000).unit("ms")
      .param(kMinInterval, 0.0,
             "lower bound on either camera's frame interval (0 = unknown: a pair waits for the next frame)")
      .range(0, 10000)
      .unit("ms")
      .param(kQueueSize, 10, "frames held per side while the other side is awaited").range(1, 1000)
      .param(kFormat, StereoFormat::Bgr8, "pixel format of both streams");
  s.output_typed_by(kLeftOut, kFormat, kFormatTypes, "left view of each pair")
      .output_typed_by(kRightOut, kFormat, kFormatTypes, "right view of each pair");
  return s;
}

void PairNode::open(const Params& p, OpenContext& ctx) {
  format_ = p.get(kFormat);
  slop_ms_ = p.get(kSlop);
  check_input_type(ctx, kLeft.index, kLeft.name, format_);
  check_input_type(ctx, kRight.index, kRight.name, format_);
  PairerConfig config;
  config.slop = static_cast<Nanos>(p.get(kSlop) * kNanosPerMs);
  config.min_interval = static_cast<Nanos>(p.get(kMinInterval) * kNanosPerMs);
  config.queue_size = static_cast<std::size_t>(p.get(kQueueSize));
  pairer_ = std::make_unique<Pairer>(config);
}

void PairNode::process(Context& ctx) {
  // The packets on each input this node has not taken yet (a Latest input shows the newest).
  std::array<const Packet*, 2> fresh{};
  const std::array<const char*, 2> names{kLeft.name, kRight.name};
  for (std::size_t s = 0; s < 2; ++s) {
    const Packet* p = ctx.packet(static_cast<int>(s));
    if (p == nullptr || p->seq() <= last_seq_[s]) continue;
    if (last_seq_[s] >= 0 && p->seq() > last_seq_[s] + 1) {
      missed_[s] += p->seq() - last_seq_[s] - 1;
      missed_warn_(ctx.log(), "{} seq {} came after {}", names[s], p->seq(), last_seq_[s]);
    }
    last_seq_[s] = p->seq();
    check_frame(p->get<cv::Mat>(), names[s], format_);
    fresh[s] = p;
  }
  std::int64_t dropped_before = pairer_->counts().dropped(Side::Left) + pairer_->counts().dropped(Side::Right);
  bool right_first = fresh[0] && fresh[1] && fresh[1]->capture() < fresh[0]->capture();
  for (std::size_t k = 0; k < 2; ++k) {
    std::size_t s = right_first ? 1 - k : k;
    if (fresh[s]) pairer_->push(static_cast<Side>(s), fresh[s]->capture(), *fresh[s], ready_);
  }
  std::int64_t dropped = pairer_->counts().dropped(Side::Left) + pairer_->counts().dropped(Side::Right);
  for (std::int64_t i = dropped_before; i < dropped; ++i)
    dropped_(ctx.log(), "slop {} ms; the counts per side and reason are logged at close", slop_ms_);
  emit(ctx);
}

void PairNode::emit(Context& ctx) {
  for (Pairer::Pair& pair : ready_) {
    std::int64_t seq = next_seq_++;
    Nanos capture = std::min(pair.left.t, pair.right.t);
    ctx.emit_packet(kLeftOut.index, pair.left.value.restamped(seq, capture));
    ctx.emit_packet(kRightOut.index, pair.right.value.restamped(seq, capture));
  }
  ready_.clear();
}

void PairNode::close(Context& ctx) {
  pairer_->end(Side::Left, ready_);
  pairer_->end(Side::Right, ready_);
  emit(ctx);
  const PairCounts& c = pairer_->counts();
  std::int64_t dropped = c.dropped(Side::Left) + c.dropped(Side::Right) + missed_[0] + missed_[1];
  auto level = dropped > 0 ? spdlog::level::warn : spdlog::level::info;
  ctx.log().log(level,
                "{} pairs; dropped left {} (unpaired {}, out of order {}, overflow {}, replaced unseen {}), "
                "right {} (unpaired {}, out of order {}, overflow {}, replaced unseen {})",
                c.pairs, c.dropped(Side::Left) + missed_[0], c.unpaired[0], c.out_of_order[0], c.overflow[0],
                missed_[0], c.dropped(Side::Right) + missed_[1], c.unpaired[1], c.out_of_order[1], c.overflow[1],
                missed_[1]);
}

NodeSpec SplitNode::spec() {
  NodeSpec s("stereo.split", "Cuts the frame of a single-device stereo camera into left and right views");
  s.input(kImage, "image", "a frame holding both views")
      .param(kLayout, StereoLayout::SideBySide, "side_by_side: left half is the left view; top_bottom: top half")
      .param(kFormat, StereoFormat::Bgr8, "pixel format of the frames");
  s.output_typed_by(kLeft, kFormat, kFormatTypes, "left view (a view into the frame)")
      .output_typed_by(kRight, kFormat, kFormatTypes, "right view (a view into the frame)");
  return s;
}

void SplitNode::open(const Params& p, OpenContext& ctx) {
  layout_ = p.get(kLayout);
  format_ = p.get(kFormat);
  check_input_type(ctx, kImage.index, kImage.name, format_);
}

void SplitNode::process(Context& ctx) {
  const cv::Mat& frame = ctx.in(kImage);
  check_frame(frame, kImage.name, format_);
  auto [left, right] = split_stereo(frame, layout_);
  ctx.emit(kLeft, std::move(left));
  ctx.emit(kRight, std::move(right));
}

}  // namespace mxr::stereo
