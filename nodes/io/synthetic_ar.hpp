// The thesis's AR scene (5.3, 5.5), synthetic and with exact truth: a rectified stereo rig
// looks down at a table that carries an AprilTag (tag36h11, drawn from libapriltag's
// family code), and a skin-coloured hand (a union of ellipsoids: palm, curled fingers,
// thumb) moves on a known path over and around the tag, touching the points
// (+-0.09, 0, -0.02) m of the marker frame in turn (where hand_ar's arrows are). A light
// above and to the left casts the hand's soft shadow on the table, darker and a little
// more saturated there (light bounced off the table itself), so shadow suppression has
// work; the views are blurred (the lens) and get sensor noise.
//
// Frames (marker frame of DESIGN.md: x right, y down as the tag is drawn, z into the tag
// and the table): the tag lies at the origin with its top edge away from the camera; the
// left camera sits `camera_height` above the table and looks down at `tilt` degrees onto
// the tag's centre. Truth per frame: the true left disparity, the hand's mask in the left
// view, the hand's bounding sphere (the smallest sphere holding every ellipsoid) in the
// left camera frame, and the tag's corners and pose (left camera frame).
//
// Cost: the table, the tag and their disparity are drawn once (supersampled) at
// construction; a frame copies them and redraws only the hand's and the shadow's
// rectangles, then adds noise from a bank made at construction. Deterministic per seed.
// source.synthetic_ar leaves out the right view and the truth when no one reads them.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "nodes/types.hpp"

namespace mxr {

struct SyntheticArOptions {
  cv::Size size{640, 480};
  double focal = 500;          // px
  double baseline = 0.06;      // m
  double camera_height = 0.5;  // m above the table
  double tilt_deg = 40;        // the camera looks down this far below the horizontal
  int tag_id = 0;
  double tag_size = 0.08;      // m, the black square's edge
  double noise = 2.0;          // sensor noise, grey levels (standard deviation)
  double blur = 0.8;           // lens blur, px (Gaussian sigma); 0 = none
  int frames_per_cycle = 300;  // the hand's path, then it starts again
  unsigned seed = 7;
};

// One ellipsoid of the hand, in the hand's frame (x across the palm towards the thumb,
// y along the fingers, z out of the back of the hand).
struct Ellipsoid {
  cv::Vec3d centre;
  cv::Matx33d rotation = cv::Matx33d::eye();  // ellipsoid axes -> hand frame
  cv::Vec3d semi_axes;
};

// The hand: its ellipsoids and the smallest sphere that holds them, in its own frame.
struct HandModel {
  std::vector<Ellipsoid> parts;
  cv::Vec3d centre;  // of the bounding sphere
  double radius = 0;
};
HandModel synthetic_hand();

// Smallest sphere enclosing the points (Welzl's algorithm, move-to-front).
void enclosing_sphere(std::vector<cv::Vec3d> points, cv::Vec3d& centre, double& radius);

struct HandPose {
  cv::Matx33d rotation;  // hand frame -> marker frame
  cv::Vec3d position;    // hand origin, marker frame (m)
};

// Where the hand is in frame n (marker frame).
HandPose synthetic_hand_pose(const SyntheticArOptions& options, std::int64_t n);

struct SyntheticArFrame {
  cv::Mat left, right;  // CV_8UC3
  cv::Mat disparity;    // CV_32FC1, true left disparity (px)
  cv::Mat hand_mask;    // CV_8UC1, 255 where the left view sees the hand
  Sphere3d hand;        // true bounding sphere, left camera frame
  bool hand_seen = false;  // some hand pixel is in the left view
  bool tag_seen = false;   // the tag and its white border are all in view, neither covered
                           // by the hand nor in its shadow
};

// What render() draws besides the left view; a source leaves out what no one reads.
struct SyntheticArParts {
  bool right = true;  // the right view
  bool truth = true;  // disparity, hand_mask, hand_seen and tag_seen
};

class SyntheticArRenderer {
 public:
  explicit SyntheticArRenderer(const SyntheticArOptions& options);
  ~SyntheticArRenderer();

  const SyntheticArOptions& options() const { return options_; }
  const Rig& rig() const { return rig_; }
  // The tag: corners (marker order, OpenCV pixels of the left view), centre and pose.
  const Marker& tag() const { return tag_; }
  const HandModel& hand() const { return hand_; }

  // Draws frame n into `frame`, reusing its buffers when they fit; the parts left out keep
  // what they held (hand_seen and tag_seen: false). The left view is the same either way.
  // One call at a time (it keeps scratch buffers).
  void render(std::int64_t n, SyntheticArFrame& frame, SyntheticArParts drawn = {}) const;

 private:
  struct View;
  class SkinTexture;
  void draw_static(View& view, const cv::Mat& tag_image, double tag_lo, double tag_hi);

  SyntheticArOptions options_;
  Rig rig_;
  Marker tag_;
  HandModel hand_;
  std::unique_ptr<SkinTexture> skin_;
  cv::Matx33d R_;            // marker frame -> camera frame (both cameras)
  cv::Vec3d light_;          // unit, towards the light, marker frame
  std::vector<View> views_;  // left, right
  cv::Mat table_texture_;    // brightness factors over the table, CV_32F
  cv::Mat noise_up_, noise_down_;  // CV_8UC3, the noise's + and - parts, larger than a
                                   // frame: read at an offset that changes per frame
  bool tag_in_view_ = false; // the tag's paper is all inside the left view
  cv::Rect tag_box_;         // its bounding box there
  cv::Mat tag_quad_;         // and the paper's pixels in that box (255)
  mutable std::array<cv::Mat, 2> work_, blurred_;  // per view: the changed rectangle
};

}  // namespace mxr
