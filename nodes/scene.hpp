// The virtual scene of an application, stated once and read by both render.scene (what
// to draw) and interact.collision (what a hand can touch, and what touching does): a
// scene file, or the same list inline in the node's `scene` param.
//
//   {"format": "mxr.scene", "version": 1, "doc": "...", "objects": [
//     {"name": "model", "shape": "mesh", "mesh": "dwarf.obj", "marker": 0,
//      "offset": [0, 0, -0.04], "half": [0.04, 0.04, 0.04], "colour": [0.8, 0.7, 0.5]},
//     {"name": "left_arrow", "shape": "arrow", "marker": 0, "offset": [-0.09, 0, -0.01],
//      "rotation": [0, 0, 180], "half": [0.03, 0.015, 0.005], "colour": [0.9, 0.2, 0.2],
//      "while_touched": [{"target": "model", "turn": {"axis": [0, 0, 1], "rate": -90}}]}]}
//
// An object is carried by a marker's pose (`marker`: its id; DESIGN.md's marker frame,
// x right, y down, z into the marker, so z < 0 is in front of it) or fixed in the camera
// frame (no `marker`). `offset` (m) places its origin in that parent frame, `rotation`
// (degrees about x, then y, then z of the parent) turns it.
// shape: sphere (`radius`, m) | box (`half`: [hx, hy, hz], m) | cube (`half`: h or
// [h, h, h]) | arrow (points along +x, fills its box) | plane (in z = 0, `half`:
// [hx, hy] or [hx, hy, 0]) | mesh (an OBJ file, scaled uniformly into its box) | axes
// (`length`, m; drawn, never touched). The box of half extents `half` in the object's
// frame is both the drawn extent and the collision shape: a sphere collides as a sphere,
// everything else as that oriented box. `collide: false` leaves an object out of the
// collisions. colour / highlight (drawn while touched) are RGB in 0..1.
// Reactions, in `while_touched` (a list), change another object while this one is
// touched: {"target": name, "turn": {"axis": [x, y, z], "rate": deg/s}} turns it about
// the axis (parent frame, through its origin) and keeps the angle when released;
// {"target": name, "colour": [r, g, b]} recolours it; {"target": name, "show": true}
// shows it only while touched, "show": false hides it while touched. An object with
// "visible": false starts hidden.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/types.hpp"

namespace mxr {

enum class SceneShape { Sphere, Box, Cube, Arrow, Plane, Mesh, Axes };
const char* to_string(SceneShape shape);

struct Reaction {
  enum class Kind { Turn, Colour, Show };
  Kind kind = Kind::Turn;
  int target = -1;  // index into Scene::objects
  cv::Vec3d axis{0, 0, 1};  // Turn: unit axis in the target's parent frame
  double rate = 0;          // Turn: deg/s
  cv::Vec3f colour{1, 1, 1};
  bool show = true;  // Show: visible while touched (true) or hidden while touched (false)
};

struct SceneObject {
  std::string name;
  SceneShape shape = SceneShape::Cube;
  std::string mesh;  // OBJ path, for SceneShape::Mesh
  int marker = -1;   // -1: fixed in the camera frame
  cv::Vec3d offset{0, 0, 0};
  cv::Vec3d rotation_deg{0, 0, 0};
  double radius = 0;        // Sphere
  cv::Vec3d half{0, 0, 0};  // the object's box (a sphere's is radius on every axis)
  double length = 0;        // Axes
  cv::Vec3f colour{0.8f, 0.8f, 0.8f};
  cv::Vec3f highlight{1.0f, 0.9f, 0.1f};
  bool lit = true;
  bool visible = true;
  bool collide = true;
  std::vector<Reaction> while_touched;

  // Rotation of the object's frame in its parent frame (rotation_deg: x, then y, then z).
  cv::Matx33d rotation() const;
};

struct Scene {
  std::vector<SceneObject> objects;
  int find(const std::string& name) const;  // -1 when absent
};

// What changes from frame to frame, per scene object.
struct ObjectState {
  bool seen = false;     // its marker's pose is known this frame (always for camera-fixed)
  bool visible = true;
  bool touched = false;  // by a hand sphere this frame
  cv::Matx33d turn = cv::Matx33d::eye();  // accumulated reaction turn, parent frame
  cv::Vec3f colour{0.8f, 0.8f, 0.8f};     // as it is drawn (highlight, reaction colour)
  cv::Matx33d rotation = cv::Matx33d::eye();  // object frame -> camera frame
  cv::Vec3d position{0, 0, 0};                // object origin, camera frame
};
// The `scene_state` port type: the scene and its objects' states, in scene order.
struct SceneState {
  std::shared_ptr<const Scene> scene;
  std::vector<ObjectState> objects;
};

// Parses a scene: `value` is a file path (a JSON file with format "mxr.scene", relative
// to `base_dir`, the graph file's folder; its meshes relative to its own folder) or the
// objects list itself (meshes relative to `base_dir`). Throws mxr::Error saying where:
// "scenes/a.json:12:9: objects[2].half: must be [hx, hy, hz] > 0 m (got [0.1,0])", or
// "objects[2].half: ..." inline.
Scene load_scene(const json& value, const std::string& base_dir = "");
// The same checks as a spec rule: "" when fine, else the message.
std::string check_scene_param(const json& value, const std::string& base_dir = "");

// The state before any frame: every object at rest, visible as declared.
SceneState initial_state(std::shared_ptr<const Scene> scene);

// Places every object for this frame's markers (camera-fixed ones always), keeping the
// accumulated turns: sets seen, rotation, position and the drawn colour from touched.
void place_objects(const Markers& markers, SceneState& state);

// Gap between a hand sphere and an object's own shape, metres: the sphere's distance to
// the object's sphere or oriented box minus its radius (negative: overlapping, as deep as
// the sphere reaches in). The object must be placed (state.seen).
double sphere_gap(const SceneObject& object, const ObjectState& state, const cv::Point3d& centre,
                  double radius);

// Applies the reactions of the touched objects for `dt` seconds: turns accumulate,
// colour and show/hide hold while their trigger is touched.
void apply_reactions(double dt, SceneState& state);

json to_json(const SceneState& state);

}  // namespace mxr
