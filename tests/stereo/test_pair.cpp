// stereo.pair's approximate-time pairing on timestamp sequences (jitter, gaps, one stream
// faster, one stream ending, stalls), stereo.split on synthetic frames, and both nodes
// through NodeRunner and the scheduler.
#include <doctest/doctest.h>

#include <opencv2/core.hpp>

#include "nodes/register_all.hpp"
#include "nodes/stereo/pair.hpp"
#include "runtime/graph.hpp"
#include "runtime/node_runner.hpp"
#include "runtime/scheduler.hpp"
#include "tests/support/error_of.hpp"

namespace {

using mxr::testing::error_of;

using mxr::json;
using mxr::Nanos;
using mxr::stereo::ApproximatePairer;
using mxr::stereo::PairerConfig;
using mxr::stereo::Side;
using Pairer = ApproximatePairer<int>;

constexpr Nanos kMs = 1'000'000;

PairerConfig config(double slop_ms, double min_interval_ms = 0, std::size_t queue = 10) {
  PairerConfig c;
  c.slop = static_cast<Nanos>(slop_ms * kMs);
  c.min_interval = static_cast<Nanos>(min_interval_ms * kMs);
  c.queue_size = queue;
  return c;
}

// A frame: its stream, capture time and an id the test recognises in the pairs.
struct Frame {
  Side side;
  Nanos t;
  int id;
};

// Feeds `frames` in the order given, then ends both streams; the (left id, right id) pairs.
std::vector<std::pair<int, int>> run(Pairer& pairer, const std::vector<Frame>& frames) {
  std::vector<Pairer::Pair> out;
  for (const Frame& f : frames) pairer.push(f.side, f.t, f.id, out);
  pairer.end(Side::Left, out);
  pairer.end(Side::Right, out);
  std::vector<std::pair<int, int>> ids;
  for (const auto& p : out) ids.emplace_back(p.left.value, p.right.value);
  return ids;
}

// Two cameras at `period_ms`, the right one `offset_ms` behind, with a deterministic jitter
// of up to +-jitter_ms on each frame; frame k of either side has id k. Interleaved by time.
std::vector<Frame> two_cameras(int n, double period_ms, double offset_ms, double jitter_ms) {
  std::vector<Frame> frames;
  cv::RNG rng(12);
  for (int k = 0; k < n; ++k) {
    double tl = k * period_ms + rng.uniform(-jitter_ms, jitter_ms);
    double tr = k * period_ms + offset_ms + rng.uniform(-jitter_ms, jitter_ms);
    frames.push_back({Side::Left, static_cast<Nanos>(tl * kMs), k});
    frames.push_back({Side::Right, static_cast<Nanos>(tr * kMs), k});
  }
  std::stable_sort(frames.begin(), frames.end(), [](const Frame& a, const Frame& b) { return a.t < b.t; });
  return frames;
}

std::vector<std::pair<int, int>> same_index_pairs(int from, int to, const std::vector<int>& missing = {}) {
  std::vector<std::pair<int, int>> out;
  for (int k = from; k < to; ++k)
    if (std::find(missing.begin(), missing.end(), k) == missing.end()) out.emplace_back(k, k);
  return out;
}

TEST_CASE("pair: frames with equal capture times pair at once, nothing dropped") {
  Pairer pairer(config(5));
  std::vector<Pairer::Pair> out;
  for (int k = 0; k < 4; ++k) {
    pairer.push(Side::Left, k * 33 * kMs, k, out);
    pairer.push(Side::Right, k * 33 * kMs, k, out);
    REQUIRE(out.size() == static_cast<std::size_t>(k + 1));  // no wait for the next frame
    CHECK(out.back().left.value == k);
    CHECK(out.back().right.value == k);
  }
  CHECK(pairer.counts().pairs == 4);
  CHECK(pairer.counts().dropped(Side::Left) == 0);
  CHECK(pairer.counts().dropped(Side::Right) == 0);
}

TEST_CASE("pair: two 30 fps cameras 6 ms apart with +-3 ms jitter pair frame by frame") {
  Pairer pairer(config(12));
  auto pairs = run(pairer, two_cameras(100, 33.3, 6, 3));
  CHECK(pairs == same_index_pairs(0, 100));
  CHECK(pairer.counts().dropped(Side::Left) == 0);
  CHECK(pairer.counts().dropped(Side::Right) == 0);
}

TEST_CASE("pair: a gap in one stream drops exactly the frames left without a partner") {
  auto frames = two_cameras(40, 33.3, 4, 2);
  // The right camera loses frames 3, 17 and 18; the left loses 30.
  std::erase_if(frames, [](const Frame& f) {
    return (f.side == Side::Right && (f.id == 3 || f.id == 17 || f.id == 18)) || (f.side == Side::Left && f.id == 30);
  });
  Pairer pairer(config(10));
  auto pairs = run(pairer, frames);
  CHECK(pairs == same_index_pairs(0, 40, {3, 17, 18, 30}));
  CHECK(pairer.counts().unpaired[0] == 3);
  CHECK(pairer.counts().unpaired[1] == 1);
  CHECK(pairer.counts().pairs == 36);
}

TEST_CASE("pair: a 60 fps left camera against a 30 fps right one pairs each right frame with its nearest") {
  std::vector<Frame> frames;
  for (int k = 0; k < 60; ++k) frames.push_back({Side::Left, static_cast<Nanos>(k * 16.667 * kMs), k});
  for (int k = 0; k < 30; ++k) frames.push_back({Side::Right, static_cast<Nanos>((k * 33.333 + 5) * kMs), k});
  std::stable_sort(frames.begin(), frames.end(), [](const Frame& a, const Frame& b) { return a.t < b.t; });
  Pairer pairer(config(8));
  auto pairs = run(pairer, frames);
  std::vector<std::pair<int, int>> expected;
  for (int k = 0; k < 30; ++k) expected.emplace_back(2 * k, k);  // 5 ms from left 2k, 11.7 ms from 2k+1
  CHECK(pairs == expected);
  CHECK(pairer.counts().unpaired[0] == 30);
  CHECK(pairer.counts().unpaired[1] == 0);
}

TEST_CASE("pair: the nearest partner wins over the first one within slop") {
  Pairer pairer(config(10));
  auto pairs = run(pairer, {{Side::Left, 0, 0}, {Side::Right, 9 * kMs, 0}, {Side::Left, 10 * kMs, 1},
                            {Side::Left, 20 * kMs, 2}});
  CHECK(pairs == std::vector<std::pair<int, int>>{{1, 0}});
  CHECK(pairer.counts().unpaired[0] == 2);
}

TEST_CASE("pair: a pair waits for the next frame unless min_interval says none can be closer") {
  std::vector<Pairer::Pair> out;
  Pairer waits(config(10));
  waits.push(Side::Left, 0, 0, out);
  waits.push(Side::Right, 2 * kMs, 0, out);
  CHECK(out.empty());  // a left frame before 4 ms would be closer to the right one
  waits.push(Side::Left, 33 * kMs, 1, out);
  REQUIRE(out.size() == 1);
  CHECK(out[0].left.value == 0);

  out.clear();
  Pairer bounded(config(10, 20));
  bounded.push(Side::Left, 0, 0, out);
  bounded.push(Side::Right, 2 * kMs, 0, out);
  CHECK(out.size() == 1);  // the next left frame comes 20 ms later at the earliest
}

TEST_CASE("pair: when one stream ends the other's frames are dropped, not held") {
  std::vector<Frame> frames;
  for (int k = 0; k < 10; ++k) {
    frames.push_back({Side::Left, k * 33 * kMs, k});
    if (k < 5) frames.push_back({Side::Right, k * 33 * kMs + kMs, k});
  }
  Pairer pairer(config(5));
  std::vector<Pairer::Pair> out;
  for (const Frame& f : frames)
    if (f.t < 5 * 33 * kMs) pairer.push(f.side, f.t, f.id, out);
  pairer.end(Side::Right, out);
  CHECK(out.size() == 4);  // left 4 waits for left 5, which might be closer to right 4
  for (const Frame& f : frames)
    if (f.t >= 5 * 33 * kMs) pairer.push(f.side, f.t, f.id, out);
  CHECK(pairer.held(Side::Left) == 0);
  CHECK(pairer.counts().unpaired[0] == 5);
  CHECK(pairer.counts().pairs == 5);
}

TEST_CASE("pair: a stalled camera bounds what the other side holds, counting the overflow") {
  Pairer pairer(config(5, 20, 10));
  std::vector<Pairer::Pair> out;
  pairer.push(Side::Right, 0, 0, out);
  for (int k = 0; k < 25; ++k) pairer.push(Side::Left, (k * 33 + 1) * kMs, k, out);
  // Left 0 paired with right 0 at once (min_interval); then the right camera stopped.
  CHECK(out.size() == 1);
  CHECK(pairer.held(Side::Left) == 10);
  CHECK(pairer.counts().overflow[0] == 14);
  CHECK(pairer.counts().unpaired[0] == 0);
}

TEST_CASE("pair: frames out of capture order are dropped and counted") {
  Pairer pairer(config(5));
  auto pairs = run(pairer, {{Side::Left, 0, 0}, {Side::Left, 33 * kMs, 1}, {Side::Left, 20 * kMs, 2},
                            {Side::Left, 33 * kMs, 3}, {Side::Right, 34 * kMs, 1}});
  CHECK(pairs == std::vector<std::pair<int, int>>{{1, 1}});
  CHECK(pairer.counts().out_of_order[0] == 2);
  CHECK(pairer.counts().unpaired[0] == 1);
}

TEST_CASE("pair: streams further apart than the slop pair nothing and drop everything") {
  Pairer pairer(config(10));
  auto pairs = run(pairer, two_cameras(20, 33.3, 15, 0));
  CHECK(pairs.empty());
  CHECK(pairer.counts().unpaired[0] == 20);
  CHECK(pairer.counts().unpaired[1] == 20);
}

// A frame whose left half is `l` and right half `r` (or top and bottom).
cv::Mat halves(cv::Size size, int type, bool side_by_side, int l, int r) {
  cv::Mat m(size, type);
  if (side_by_side) {
    m.colRange(0, size.width / 2).setTo(cv::Scalar::all(l));
    m.colRange(size.width / 2, size.width).setTo(cv::Scalar::all(r));
  } else {
    m.rowRange(0, size.height / 2).setTo(cv::Scalar::all(l));
    m.rowRange(size.height / 2, size.height).setTo(cv::Scalar::all(r));
  }
  return m;
}

TEST_CASE("split: side by side and top-bottom frames become views of each half") {
  using mxr::stereo::StereoLayout;
  for (int type : {CV_8UC1, CV_8UC3}) {
    cv::Mat sbs = halves({640, 240}, type, true, 10, 200);
    auto [l, r] = mxr::stereo::split_stereo(sbs, StereoLayout::SideBySide);
    CHECK(l.size() == cv::Size(320, 240));
    CHECK(r.size() == cv::Size(320, 240));
    CHECK(cv::norm(l, cv::Mat(l.size(), type, cv::Scalar::all(10)), cv::NORM_INF) == 0);
    CHECK(cv::norm(r, cv::Mat(r.size(), type, cv::Scalar::all(200)), cv::NORM_INF) == 0);
    CHECK(l.data == sbs.data);  // views, no copy
    CHECK(r.data == sbs.ptr(0, 320));

    cv::Mat tb = halves({320, 480}, type, false, 30, 90);
    auto [top, bottom] = mxr::stereo::split_stereo(tb, StereoLayout::TopBottom);
    CHECK(top.size() == cv::Size(320, 240));
    CHECK(cv::norm(top, cv::Mat(top.size(), type, cv::Scalar::all(30)), cv::NORM_INF) == 0);
    CHECK(cv::norm(bottom, cv::Mat(bottom.size(), type, cv::Scalar::all(90)), cv::NORM_INF) == 0);
  }
}

TEST_CASE("split: an odd width (or height) is an error naming the size") {
  using mxr::stereo::StereoLayout;
  CHECK(error_of([] { mxr::stereo::split_stereo(cv::Mat(480, 641, CV_8UC3), StereoLayout::SideBySide); }) ==
        "a side_by_side frame needs an even width to split into two views, got 641x480");
  CHECK(error_of([] { mxr::stereo::split_stereo(cv::Mat(481, 640, CV_8UC1), StereoLayout::TopBottom); }) ==
        "a top_bottom frame needs an even height to split into two views, got 640x481");
  CHECK(error_of([] { mxr::stereo::split_stereo(cv::Mat(481, 640, CV_8UC1), StereoLayout::SideBySide); }) == "");
}

mxr::Packet frame_at(const cv::Mat& m, std::int64_t seq, Nanos capture) {
  return mxr::Packet::make<cv::Mat>(m, seq, capture);
}

TEST_CASE("stereo.pair node: pairs by capture time, renumbers pairs, passes frames uncopied") {
  mxr::NodeRunner r(mxr::builtin_registry(), "stereo.pair", {{"slop", 5}, {"format", "gray8"}});
  std::vector<cv::Mat> left, right;
  for (int k = 0; k < 6; ++k) {
    left.push_back(cv::Mat(8, 8, CV_8UC1, cv::Scalar(k)));
    right.push_back(cv::Mat(8, 8, CV_8UC1, cv::Scalar(100 + k)));
  }
  // The right camera's frame 2 is lost; its seqs run on, as a source's do.
  std::int64_t rs = 0;
  for (int k = 0; k < 6; ++k) {
    r.push("left", frame_at(left[k], k, k * 33 * kMs));
    if (k != 2) r.push("right", frame_at(right[k], rs++, k * 33 * kMs + 2 * kMs));
  }
  r.run();
  r.close();
  const auto& lo = r.outputs("left");
  const auto& ro = r.outputs("right");
  REQUIRE(lo.size() == 5);
  REQUIRE(ro.size() == 5);
  std::vector<int> expected_k{0, 1, 3, 4, 5};
  for (std::size_t i = 0; i < 5; ++i) {
    int k = expected_k[i];
    CHECK(lo[i].seq() == static_cast<std::int64_t>(i));
    CHECK(ro[i].seq() == static_cast<std::int64_t>(i));
    CHECK(lo[i].capture() == k * 33 * kMs);  // the earlier of the two
    CHECK(ro[i].capture() == k * 33 * kMs);
    CHECK(lo[i].get<cv::Mat>().data == left[k].data);
    CHECK(ro[i].get<cv::Mat>().data == right[k].data);
  }
}

TEST_CASE("stereo.pair node: a frame of the wrong format is an error naming port and types") {
  mxr::NodeRunner r(mxr::builtin_registry(), "stereo.pair", json{{"format", "bgr8"}});
  r.push("left", frame_at(cv::Mat(4, 6, CV_8UC1), 0, 0));
  CHECK(error_of([&] { r.run(); }) == "left: format bgr8 expects CV_8UC3, got CV_8UC1 (6x4)");
}

TEST_CASE("stereo.split node: halves of each frame on left and right; odd widths rejected") {
  mxr::NodeRunner r(mxr::builtin_registry(), "stereo.split", json{{"layout", "side_by_side"}});
  cv::Mat frame = halves({64, 16}, CV_8UC3, true, 7, 70);
  r.push("image", frame, 3);
  r.run();
  const cv::Mat& l = r.output<cv::Mat>("left", 0);
  const cv::Mat& rr = r.output<cv::Mat>("right", 0);
  CHECK(r.outputs("left")[0].seq() == 3);
  CHECK(cv::norm(l, cv::Mat(16, 32, CV_8UC3, cv::Scalar::all(7)), cv::NORM_INF) == 0);
  CHECK(cv::norm(rr, cv::Mat(16, 32, CV_8UC3, cv::Scalar::all(70)), cv::NORM_INF) == 0);

  mxr::NodeRunner odd(mxr::builtin_registry(), "stereo.split", json::object());
  odd.push("image", cv::Mat(16, 63, CV_8UC3, cv::Scalar::all(0)), 0);
  CHECK(error_of([&] { odd.run(); }) == "a side_by_side frame needs an even width to split into two views, got 63x16");
}

json split_pair_graph(const std::string& split_format) {
  return {{"format", "mxr.graph"},
          {"version", 1},
          {"partitions", {{"pool", {{"threads", 2}}}}},
          {"nodes",
           {{{"id", "cam"}, {"type", "source.test_pattern"}, {"partition", "pool"},
             {"params", {{"pattern", "ball"}, {"width", 64}, {"height", 32}, {"count", 12}}}},
            {{"id", "split"}, {"type", "stereo.split"}, {"partition", "pool"}, {"params", {{"format", split_format}}}},
            {{"id", "pair"}, {"type", "stereo.pair"}, {"partition", "pool"}, {"params", {{"slop", 1}}}},
            {{"id", "out"}, {"type", "sink.null"}, {"partition", "pool"}}}},
          {"edges",
           {{{"from", "cam.image"}, {"to", "split.image"}},
            {{"from", "split.left"}, {"to", "pair.left"}, {"queue", {{"capacity", 1}}}},
            {{"from", "split.right"}, {"to", "pair.right"}, {"queue", {{"capacity", 1}}}},
            {{"from", "pair.left"}, {"to", "out.in"}}}}};
}

TEST_CASE("stereo.split -> stereo.pair in a graph: every frame paired, none dropped" * doctest::timeout(60)) {
  mxr::Graph g = mxr::load_graph_text(split_pair_graph("bgr8").dump(), "pair.json", mxr::builtin_registry());
  mxr::Scheduler s(g, {});
  s.open();
  s.run();
  auto stats = s.stats();
  for (const auto& n : stats.nodes) {
    if (n.id == "pair") CHECK(n.dropped == 0);
    if (n.id == "out") CHECK(n.fired == 12);
  }
}

TEST_CASE("stereo.split: a format that contradicts the source's port type fails at open") {
  mxr::Graph g = mxr::load_graph_text(split_pair_graph("gray8").dump(), "pair.json", mxr::builtin_registry());
  mxr::Scheduler s(g, {});
  std::string e = error_of([&] { s.open(); });
  CHECK(e.find("split") != std::string::npos);
  CHECK(e.find("input 'image' receives image.bgr8 but format is gray8 (image.gray8)") != std::string::npos);
}

}  // namespace
