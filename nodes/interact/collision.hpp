// interact.collision: collisions between the hand's bounding spheres and the scene's
// virtual objects, and what touching them does (thesis 5.5: "the program monitors
// collisions between the hand sphere and the UI arrows"; selecting an arrow turns the
// model). Each object collides as its own shape (nodes/scene.hpp): a sphere as a sphere,
// everything else as its box, oriented with the marker that carries it.
//
//   inputs:  spheres  spheres3d, hand spheres in the camera frame
//            markers  markers (optional, same seq): poses that carry the objects
//   outputs: events   per object: "enter" when a sphere starts touching it, "stay" while
//                     one does, "exit" when none does any more (or its marker is lost);
//                     Event.sphere is the nearest sphere, Event.distance its gap
//            state    scene_state: every object's pose, visibility, colour and touch
//                     after this frame's reactions, for render.scene
//   params:  scene       a scene file (relative to the graph file) or the objects inline
//                        (nodes/scene.hpp): the one render.scene draws
//            margin      touching when the gap is at most this (metres)
//            frame_rate  the stream's rate: a reaction's rate (per second) advances
//                        1 / frame_rate per frame, so every run turns the same
//
//   {"id": "touch", "type": "interact.collision", "params": {"scene": "scenes/hand_ar.json"}}
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nodes/scene.hpp"
#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

// The nearest hand sphere to one placed object: its index (-1: no sphere) and the gap
// between the sphere and the object's shape (negative: overlapping; NaN when none).
struct Contact {
  int sphere = -1;
  double distance = 0;
};
Contact nearest_sphere(const SceneObject& object, const ObjectState& state, const Spheres3d& spheres);

// One frame of collision monitoring: places the objects for `markers`, finds which are
// touched (state.objects[i].touched holds the previous frame's on entry), appends enter /
// stay / exit events, applies the reactions for `dt` seconds and places the objects again.
void collision_events(const Spheres3d& spheres, const Markers& markers, double margin, double dt,
                      SceneState& state, Events& events);

// One object's touch this frame against the last (s.touched): appends "enter", "stay" or
// "exit" (by: the touching sphere or blob, distance: its gap) and keeps `now`. Shared by
// interact.collision and interact.menu_hit, so both log the same events.
void touch_event(const SceneObject& object, ObjectState& s, bool now, int by, double distance, Events& events);

// Seconds since the last firing, counted in frames at `frame_rate` (a dropped frame still
// turns the model), so every run reacts the same.
class ReactionClock {
 public:
  explicit ReactionClock(double frame_rate = 30) : frame_rate_(frame_rate) {}
  double dt(std::int64_t seq);

 private:
  double frame_rate_;
  std::int64_t last_seq_ = -1;
};

class CollisionDetector : public NodeBase<CollisionDetector> {
 public:
  static constexpr In<Spheres3d> kSpheres{0, "spheres"};
  static constexpr In<Markers> kMarkers{1, "markers"};
  static constexpr Out<Events> kEvents{0, "events"};
  static constexpr Out<SceneState> kState{1, "state"};
  static inline const Param<json> kScene{"scene"};
  static inline const Param<double> kMargin{"margin"}, kFrameRate{"frame_rate"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  SceneState state_;
  double margin_ = 0;
  ReactionClock clock_;
};

}  // namespace mxr
