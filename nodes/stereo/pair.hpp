// Two cameras into one stereo stream: approximate-time pairing of two image streams by
// capture time (ROS message_filters' ApproximateTime policy, for two streams with a stated
// slop), and cutting the frame of a single-device stereo camera into left and right.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "runtime/packet.hpp"

namespace mxr::stereo {

enum class Side { Left = 0, Right = 1 };

struct PairerConfig {
  Nanos slop = 0;          // the most two paired capture times may differ
  Nanos min_interval = 0;  // a lower bound on either stream's frame interval; 0 = none known
  std::size_t queue_size = 10;  // frames held per side while waiting for a partner
};

// Why frames were dropped, per side (index by Side).
struct PairCounts {
  std::int64_t pairs = 0;
  std::array<std::int64_t, 2> unpaired{};      // no partner within slop, or a closer frame took it
  std::array<std::int64_t, 2> out_of_order{};  // capture time not after the previous frame's
  std::array<std::int64_t, 2> overflow{};      // held queue_size frames with no partner decided
  std::int64_t dropped(Side s) const {
    auto i = static_cast<std::size_t>(s);
    return unpaired[i] + out_of_order[i] + overflow[i];
  }
};

// Pairs frames of two streams, each in capture order, into mutually nearest (left, right)
// pairs no further apart than the slop. A pair is decided once no better partner can still
// arrive: for the earlier of the two oldest held frames, that means its stream's next frame
// is known (or cannot be closer given min_interval, or the stream has ended). So with
// min_interval 0 a pair waits for the next frame of one side, as ApproximateTime does.
template <class T>
class ApproximatePairer {
 public:
  struct Frame {
    Nanos t;
    T value;
  };
  struct Pair {
    Frame left, right;
  };

  explicit ApproximatePairer(PairerConfig config) : config_(config) {}

  // A frame of one stream; the pairs it decides are appended to `out`, oldest first.
  void push(Side side, Nanos t, T value, std::vector<Pair>& out) {
    auto s = static_cast<std::size_t>(side);
    if (seen_[s] && t <= last_[s]) {
      ++counts_.out_of_order[s];
      return;
    }
    seen_[s] = true;
    last_[s] = t;
    held_[s].push_back(Frame{t, std::move(value)});
    if (held_[s].size() > config_.queue_size) {
      held_[s].pop_front();
      ++counts_.overflow[s];
    }
    decide(out);
  }

  // That stream has ended: frames of the other side that it could have paired are decided.
  void end(Side side, std::vector<Pair>& out) {
    ended_[static_cast<std::size_t>(side)] = true;
    decide(out);
  }

  const PairCounts& counts() const { return counts_; }
  std::size_t held(Side side) const { return held_[static_cast<std::size_t>(side)].size(); }

 private:
  void drop_front(std::size_t s) {
    held_[s].pop_front();
    ++counts_.unpaired[s];
  }

  void decide(std::vector<Pair>& out) {
    for (;;) {
      if (held_[0].empty() || held_[1].empty()) {
        // An ended stream with nothing held can pair none of the other side's frames.
        for (std::size_t s = 0; s < 2; ++s) {
          std::size_t o = 1 - s;
          if (ended_[s] && held_[s].empty()) {
            counts_.unpaired[o] += static_cast<std::int64_t>(held_[o].size());
            held_[o].clear();
          }
        }
        return;
      }
      // a: the side whose oldest frame is the earlier (left on a tie); b: the other.
      std::size_t a = held_[1].front().t < held_[0].front().t ? 1 : 0, b = 1 - a;
      const Frame& fa = held_[a].front();
      const Frame& fb = held_[b].front();
      Nanos gap = fb.t - fa.t;
      // Every later frame of b is later still, so fb is fa's nearest partner.
      if (gap > config_.slop) {
        drop_front(a);
        continue;
      }
      // fb prefers a's next frame when that one is strictly closer.
      if (held_[a].size() >= 2) {
        if (held_[a][1].t - fb.t < gap) {
          drop_front(a);
          continue;
        }
      } else if (!ended_[a] && fa.t + config_.min_interval < fb.t + gap) {
        return;  // a's next frame could still be closer to fb
      }
      Frame l = std::move(held_[0].front()), r = std::move(held_[1].front());
      held_[0].pop_front();
      held_[1].pop_front();
      ++counts_.pairs;
      out.push_back(Pair{std::move(l), std::move(r)});
    }
  }

  PairerConfig config_;
  std::array<std::deque<Frame>, 2> held_;
  std::array<bool, 2> seen_{}, ended_{};
  std::array<Nanos, 2> last_{};
  PairCounts counts_;
};

// How a single-device stereo camera lays its two views into one frame.
enum class StereoLayout { SideBySide, TopBottom };

// The left and right views of `frame`, as views into it (no pixels copied): left is the
// left (or top) half. Throws mxr::Error when the split dimension is odd.
std::pair<cv::Mat, cv::Mat> split_stereo(const cv::Mat& frame, StereoLayout layout);

}  // namespace mxr::stereo
