#include "nodes/interact/collision.hpp"

#include <cmath>
#include <limits>

namespace mxr {

Contact nearest_sphere(const SceneObject& object, const ObjectState& state, const Spheres3d& spheres) {
  Contact best{-1, std::numeric_limits<double>::quiet_NaN()};
  for (std::size_t i = 0; i < spheres.size(); ++i) {
    const double gap = sphere_gap(object, state, spheres[i].centre, spheres[i].radius);
    if (best.sphere < 0 || gap < best.distance) best = {static_cast<int>(i), gap};
  }
  return best;
}

void collision_events(const Spheres3d& spheres, const Markers& markers, double margin, double dt,
                      SceneState& state, Events& events) {
  const Scene& scene = *state.scene;
  place_objects(markers, state);
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& object = scene.objects[i];
    ObjectState& s = state.objects[i];
    if (!object.collide) continue;
    const Contact c = s.seen ? nearest_sphere(object, s, spheres) : Contact{-1, std::numeric_limits<double>::quiet_NaN()};
    touch_event(object, s, c.sphere >= 0 && c.distance <= margin, c.sphere, c.distance, events);
  }
  apply_reactions(dt, state);
  place_objects(markers, state);
}

void touch_event(const SceneObject& object, ObjectState& s, bool now, int by, double distance, Events& events) {
  if (now || s.touched) events.push_back({now ? (s.touched ? "stay" : "enter") : "exit", object.name, by, distance});
  s.touched = now;
}

double ReactionClock::dt(std::int64_t seq) {
  const double frames = static_cast<double>(last_seq_ < 0 ? 1 : seq - last_seq_);
  last_seq_ = seq;
  return frames / frame_rate_;
}

NodeSpec CollisionDetector::spec() {
  return NodeSpec("interact.collision",
                  "Hand spheres against the scene's objects (spheres, oriented boxes): events and reactions")
      .input(kSpheres, "spheres3d", "hand bounding spheres, camera frame")
      .optional_input(kMarkers, "markers", "marker poses that carry the objects")
      .output(kEvents, "events", "enter / stay / exit per touched object")
      .output(kState, "scene_state", "the objects after this frame's reactions (for render.scene)")
      .required(kScene, "scene file (relative to the graph file), or the objects inline (nodes/scene.hpp)")
      .rule(kScene, "a valid scene", [](const Params& p) { return check_scene_param(p.get(kScene), p.base_dir()); })
      .param(kMargin, 0.0, "touching when the gap between the shapes is at most this")
      .unit("m")
      .param(kFrameRate, 30.0, "the stream's frame rate: reactions advance rate / frame_rate per frame")
      .range(1e-3, 1e4)
      .unit("Hz");
}

void CollisionDetector::open(const Params& params, OpenContext& ctx) {
  (void)ctx;
  state_ = initial_state(std::make_shared<const Scene>(load_scene(params.get(kScene), params.base_dir())));
  margin_ = params.get(kMargin);
  clock_ = ReactionClock(params.get(kFrameRate));
}

void CollisionDetector::process(Context& ctx) {
  static const Markers kNone;
  const Markers* markers = ctx.get(kMarkers);
  const double dt = clock_.dt(ctx.seq());
  Events events;  // a few entries: the packet owns a fresh vector each frame
  collision_events(ctx.in(kSpheres), markers ? *markers : kNone, margin_, dt, state_, events);
  ctx.emit(kEvents, std::move(events));
  ctx.emit(kState, state_);
}

}  // namespace mxr
