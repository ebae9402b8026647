// The thesis's floating menu test (5.4.2.1): "If the depth of any pixels from the
// disparity map falls within the defined depth of the virtual UI spheres a collision test
// is done": the foreground (step 1) AND the pixels within the menu depth threshold
// (step 2, interact.menu_depth), opened (step 3), boxed (step 4, body.bounding_box), and
// the boxes against the menu spheres' screen boxes (step 5, interact.menu_hit).
//
// The menu is the scene's spheres (nodes/scene.hpp) that collide, fixed in the camera
// frame (the menu floats in front of the viewer; a sphere on a marker is refused). Other
// objects are drawn by render.scene and left out of the test.
//
// interact.menu_depth: the menu depth threshold as a mask of the disparity.
//   inputs:  disparity  disparity of the left rectified image (px, NaN = invalid)
//            rig        rig, newest used: the focal length and baseline (d = f B / Z)
//   outputs: mask       255 where the disparity puts a pixel within the menu's depths
//   params:  scene      the scene file (relative to the graph file) or the objects inline
//            margin     the threshold reaches this far in front of the nearest sphere and
//                       behind the farthest (m)
//
// interact.menu_hit: 2D collisions of the boxes with the menu spheres.
//   inputs:  blobs   blobs2d: the boxes of what lies within the menu depth threshold
//            rig     rig, newest used: its rectified left camera (P1) projects the spheres,
//                    the camera of the left image the disparity, and so the boxes, are in
//                    (or camera / fx..cy params, nodes/camera_model.hpp)
//   outputs: events  per sphere: "enter" when a box starts to overlap its screen box,
//                    "stay" while one does, "exit" when none does; Event.sphere is the
//                    first overlapping blob, Event.distance NaN (the test is 2D)
//            state   scene_state after this frame's reactions, for render.scene
//   params:  scene, frame_rate (as interact.collision's)
//
//   {"id": "near", "type": "interact.menu_depth", "params": {"scene": "scenes/floating_ui.json", "margin": 0.03}}
//   {"id": "hit", "type": "interact.menu_hit", "params": {"scene": "scenes/floating_ui.json"}}
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "nodes/camera_model.hpp"
#include "nodes/interact/collision.hpp"
#include "nodes/mat_pool.hpp"
#include "nodes/scene.hpp"

namespace mxr {

// The indices of the menu's spheres in `scene`; throws mxr::Error when it has none or
// one of them rides on a marker.
std::vector<int> menu_spheres(const Scene& scene);

// The box a sphere (camera frame) covers in the image of `camera`: its edges are the
// image lines of the planes through the camera centre that touch the sphere, as
// body.bounding_sphere reads a box. Throws mxr::Error when the sphere reaches behind the
// camera's centre plane.
cv::Rect2d sphere_screen_box(const cv::Point3d& centre, double radius, const CameraModel& camera);

// The menu depth threshold: camera z from the nearest menu sphere's front (centre z -
// radius) less `margin` to the farthest one's back plus `margin`, m.
struct DepthRange {
  double near = 0, far = 0;
};
DepthRange menu_depth_range(const Scene& scene, double margin);

// One frame of the test: the menu spheres (placed, camera frame) against the blobs'
// boxes; overlapping boxes touch (state.objects[i].touched holds the previous frame's on
// entry). Appends enter / stay / exit events and applies the reactions for `dt` seconds.
void menu_hits(const Blobs2d& blobs, const CameraModel& camera, const std::vector<int>& menu, double dt,
               SceneState& state, Events& events);

class MenuDepth : public NodeBase<MenuDepth> {
 public:
  static constexpr In<cv::Mat> kDisparity{0, "disparity"};
  static constexpr In<Rig> kRig{1, "rig"};
  static constexpr Out<cv::Mat> kMask{0, "mask"};
  static inline const Param<json> kScene{"scene"};
  static inline const Param<double> kMargin{"margin"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  DepthRange range_;
  MatPool pool_;
};

class MenuHit : public NodeBase<MenuHit> {
 public:
  using Camera = CameraParams<MenuHit>;
  static constexpr In<Blobs2d> kBlobs{0, "blobs"};
  static constexpr In<Rig> kRig{1, "rig"};
  static constexpr Out<Events> kEvents{0, "events"};
  static constexpr Out<SceneState> kState{1, "state"};
  static inline const Param<json> kScene{"scene"};
  static inline const Param<double> kFrameRate{"frame_rate"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  SceneState state_;
  std::vector<int> menu_;
  CameraInput camera_;
  ReactionClock clock_;
};

}  // namespace mxr
