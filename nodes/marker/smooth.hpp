// A temporal filter on marker poses: the One Euro filter (Casiez, Roussel and Vogel, CHI
// 2012) on each tag's translation and rotation. A low-pass whose cutoff rises with the
// speed: a still tag is smoothed at `min_cutoff` (what takes away the tremble of a model
// drawn on it), a moving one at min_cutoff + beta * speed, so that the filter's lag
// (1 / (2 pi cutoff)) shrinks as the tag speeds up. Speeds are in tag sizes per second for
// translation and radians per second for rotation, so one beta serves both and any size.
#pragma once

#include <map>
#include <opencv2/core.hpp>
#include <opencv2/core/quaternion.hpp>

#include "nodes/types.hpp"
#include "runtime/port_types.hpp"

namespace mxr::marker {

struct OneEuroConfig {
  double min_cutoff = 0.5;  // Hz, the cutoff of a still tag
  double beta = 20.0;       // Hz per (tag size or radian) per second
  double d_cutoff = 1.0;    // Hz, the cutoff of the speed estimate
};

// Per marker id. A tag's first sighting, and one after it was lost for kLost, starts its
// filter at the pose as measured (the tag may have moved anywhere meanwhile).
class PoseSmoother {
 public:
  static constexpr Nanos kLost = 500'000'000;  // 0.5 s
  explicit PoseSmoother(OneEuroConfig config) : config_(config) {}
  // Smooths the pose of `m` (has_pose), seen at `time`, with black square edge `size` (m).
  // A time not after the id's last counts as 0.1 ms after it.
  void apply(Marker& m, double size, Nanos time);

 private:
  struct Track {
    Nanos time = 0;
    cv::Vec3d translation, velocity;  // filtered; m and m/s
    cv::Quatd rotation;
    cv::Vec3d angular_velocity;  // filtered, rad/s about the camera's axes
  };
  OneEuroConfig config_;
  std::map<int, Track> tracks_;
};

}  // namespace mxr::marker
