#include "nodes/interact/menu_hit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "nodes/mask/mask_ops.hpp"

namespace mxr {

namespace {

std::string named(const Scene& scene, int i) {
  return "objects[" + std::to_string(i) + "] ('" + scene.objects[static_cast<std::size_t>(i)].name + "')";
}

// The spec rule of both nodes' scene param: a readable scene with a menu.
template <class N>
std::string check_menu_scene(const Params& p, const ParamHandle<N, json>& scene_param) {
  const json value = p.get(scene_param);
  if (std::string err = check_scene_param(value, p.base_dir()); !err.empty()) return err;
  try {
    menu_spheres(load_scene(value, p.base_dir()));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

std::vector<int> menu_spheres(const Scene& scene) {
  std::vector<int> menu;
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObject& o = scene.objects[k];
    if (o.shape != SceneShape::Sphere || !o.collide) continue;
    const int i = static_cast<int>(k);
    if (o.marker >= 0)
      throw Error(named(scene, i) + ": a menu sphere floats in the camera frame, so it takes no 'marker' (got " +
                  std::to_string(o.marker) + ")");
    if (o.offset[2] - o.radius <= 0)
      throw Error(named(scene, i) + ": a menu sphere must lie in front of the camera (z - radius > 0 m, got z " +
                  std::to_string(o.offset[2]) + ", radius " + std::to_string(o.radius) + ")");
    menu.push_back(i);
  }
  if (menu.empty())
    throw Error("the scene has no menu spheres: objects with \"shape\": \"sphere\" (and collide not false), got " +
                std::to_string(scene.objects.size()) + " objects and none of them");
  return menu;
}

cv::Rect2d sphere_screen_box(const cv::Point3d& centre, double radius, const CameraModel& camera) {
  if (centre.z - radius <= 0)
    throw Error("a sphere at z " + std::to_string(centre.z) + " m of radius " + std::to_string(radius) +
                " m reaches behind the camera: it has no screen box");
  // In the plane of the optical axis and one image axis, the two rays that touch the
  // sphere lie at the centre's angle +- asin(r / distance).
  auto edges = [&](double lateral, double f, double c, double& lo, double& hi) {
    const double at = std::atan2(lateral, centre.z), spread = std::asin(radius / std::hypot(lateral, centre.z));
    lo = f * std::tan(at - spread) + c;
    hi = f * std::tan(at + spread) + c;
  };
  double x0, x1, y0, y1;
  edges(centre.x, camera.fx(), camera.cx(), x0, x1);
  edges(centre.y, camera.fy(), camera.cy(), y0, y1);
  return {x0, y0, x1 - x0, y1 - y0};
}

DepthRange menu_depth_range(const Scene& scene, double margin) {
  DepthRange range{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (int i : menu_spheres(scene)) {
    const SceneObject& o = scene.objects[static_cast<std::size_t>(i)];
    range.near = std::min(range.near, o.offset[2] - o.radius - margin);
    range.far = std::max(range.far, o.offset[2] + o.radius + margin);
  }
  // A margin deeper than the nearest sphere's front would reach behind the camera.
  range.near = std::max(range.near, 1e-6);
  return range;
}

void menu_hits(const Blobs2d& blobs, const CameraModel& camera, const std::vector<int>& menu, double dt,
               SceneState& state, Events& events) {
  const Scene& scene = *state.scene;
  place_objects({}, state);
  for (int i : menu) {
    const SceneObject& object = scene.objects[static_cast<std::size_t>(i)];
    ObjectState& s = state.objects[static_cast<std::size_t>(i)];
    const cv::Rect2d box = sphere_screen_box(cv::Point3d(s.position), object.radius, camera);
    int by = -1;
    for (std::size_t b = 0; b < blobs.size() && by < 0; ++b) {
      // A bbox counts whole pixels; pixel x covers x - 0.5 .. x + 0.5.
      const cv::Rect& r = blobs[b].bbox;
      const cv::Rect2d covered(r.x - 0.5, r.y - 0.5, r.width, r.height);
      if ((covered & box).area() > 0) by = static_cast<int>(b);
    }
    touch_event(object, s, by >= 0, by, std::numeric_limits<double>::quiet_NaN(), events);
  }
  apply_reactions(dt, state);
  place_objects({}, state);
}

NodeSpec MenuDepth::spec() {
  return NodeSpec("interact.menu_depth",
                  "The menu depth threshold (thesis 5.4): pixels whose disparity lies within the menu spheres' depths")
      .input(kDisparity, "disparity", "disparity of the left rectified image")
      .latest_input(kRig, "rig", "the rig: focal length and baseline turn depths into disparities")
      .output(kMask, "mask", "255 where the pixel lies within the menu depth threshold")
      .required(kScene, "scene file (relative to the graph file), or the objects inline: its spheres are the menu")
      .rule(kScene, "a valid scene with menu spheres", [](const Params& p) { return check_menu_scene(p, kScene); })
      .param(kMargin, 0.03, "how far the threshold reaches in front of the nearest sphere and behind the farthest")
      .range(0, 100)
      .unit("m");
}

void MenuDepth::open(const Params& params, OpenContext& ctx) {
  range_ = menu_depth_range(load_scene(params.get(kScene), params.base_dir()), params.get(kMargin));
  if (ctx.input_type(kRig.index).empty())
    throw Error("no rig: connect the 'rig' input (its focal length and baseline turn the menu's depths into disparities)");
}

void MenuDepth::process(Context& ctx) {
  const Rig* rig = ctx.get(kRig);
  if (rig == nullptr) throw Error("no rig has arrived on the 'rig' input yet");
  const double fb = rig->focal() * rig->baseline();
  const cv::Mat& disparity = ctx.in(kDisparity);
  cv::Mat out = pool_.acquire(disparity.size(), CV_8UC1);
  mask_in_range(disparity, static_cast<float>(fb / range_.far), static_cast<float>(fb / range_.near), out);
  ctx.emit(kMask, std::move(out));
}

NodeSpec MenuHit::spec() {
  NodeSpec s("interact.menu_hit",
             "2D collisions (thesis 5.4): boxes against the menu spheres' screen boxes; events and reactions");
  s.input(kBlobs, "blobs2d", "boxes of what lies within the menu depth threshold")
      .latest_input(kRig, "rig", "the rig: its rectified left camera (P1) projects the spheres")
      .output(kEvents, "events", "enter / stay / exit per touched menu sphere")
      .output(kState, "scene_state", "the objects after this frame's reactions (for render.scene)")
      .required(kScene, "scene file (relative to the graph file), or the objects inline: its spheres are the menu")
      .rule(kScene, "a valid scene with menu spheres", [](const Params& p) { return check_menu_scene(p, kScene); })
      .param(kFrameRate, 30.0, "the stream's frame rate: reactions advance rate / frame_rate per frame")
      .range(1e-3, 1e4)
      .unit("Hz");
  return Camera::declare(s);
}

void MenuHit::open(const Params& params, OpenContext& ctx) {
  const auto scene = std::make_shared<const Scene>(load_scene(params.get(kScene), params.base_dir()));
  menu_ = menu_spheres(*scene);
  state_ = initial_state(scene);
  camera_.open(Camera::read(params), ctx, kRig.index, true);
  clock_ = ReactionClock(params.get(kFrameRate));
}

void MenuHit::process(Context& ctx) {
  const CameraModel& camera = *camera_.get(ctx.get(kRig));
  const double dt = clock_.dt(ctx.seq());
  Events events;  // a few entries: the packet owns a fresh vector each frame
  menu_hits(ctx.in(kBlobs), camera, menu_, dt, state_, events);
  ctx.emit(kEvents, std::move(events));
  ctx.emit(kState, state_);
}

}  // namespace mxr
