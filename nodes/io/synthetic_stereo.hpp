// A synthetic rectified stereo rig looking at a textured wall with a coloured ball (the
// "hand") moving in front of it: the shipped default input of the application graphs,
// with exact ground truth (the ball's centre and radius, every pixel's disparity).
#pragma once

#include <opencv2/core.hpp>

#include "nodes/types.hpp"

namespace mxr {

struct SyntheticScene {
  cv::Size size{640, 480};
  double focal = 500;       // px
  double baseline = 0.06;   // m
  double wall_depth = 2.0;  // m
  double ball_radius = 0.07;               // m
  double near = 0.7, far = 1.4;            // m, the ball's depth range
  int hue = 60;                            // OpenCV hue of the ball (60 = green)
  int frames_per_cycle = 120;              // one loop of the ball's path
  unsigned seed = 7;
};

// An ideal rectified rig: identical pinhole cameras of focal `focal` px, principal point
// at the image centre, no distortion, the right one `baseline` metres to the right.
Rig ideal_rig(cv::Size size, double focal, double baseline);

// The rig of the scene (ideal_rig of its size, focal and baseline).
Rig synthetic_rig(const SyntheticScene& scene);

// Where the ball is in frame n (metres, left camera frame).
Sphere3d synthetic_ball(const SyntheticScene& scene, std::int64_t n);

class SyntheticStereoRenderer {
 public:
  explicit SyntheticStereoRenderer(const SyntheticScene& scene);
  // Draws frame n into left and right (CV_8UC3, reusing their buffers when they fit) and,
  // if asked, its true left disparity (CV_32F, px).
  void render(std::int64_t n, cv::Mat& left, cv::Mat& right, cv::Mat* disparity = nullptr) const;
  const SyntheticScene& scene() const { return scene_; }

 private:
  SyntheticScene scene_;
  cv::Mat wall_;     // grey texture, (width + wall disparity) x height
  cv::Mat shading_;  // ball texture, float factors around 1
  cv::Vec3b ball_bgr_;
};

}  // namespace mxr
