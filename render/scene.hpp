// The scene a render.scene node draws, described in its `objects` param so a graph file
// holds the whole application (thesis 5.5: a model and two arrows on a marker).
//
//   {"name": "left_arrow", "shape": "arrow", "marker": 3,
//    "offset": [-0.05, 0, -0.01], "rotation": [0, 0, 180], "scale": 0.04,
//    "colour": [0.9, 0.2, 0.2], "highlight": [1, 1, 0], "lit": true}
//
// shape: cube | sphere | arrow | plane | axes | mesh (then "mesh": "path/to/file.obj",
// relative to the graph file's folder). Every primitive fits the unit cube centred on its
// origin (an arrow points along +x, a plane lies in z = 0, axes run 0..1 along x, y, z),
// so `scale` is the object's size in metres. `marker`: the id whose pose carries the
// object (marker frame: x right, y down, z into the marker, so z < 0 is in front of it);
// without it the object is fixed in the camera frame. `rotation`: degrees about x, then
// y, then z of the parent frame. Colours are RGB in 0..1.
#pragma once

#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "runtime/port_types.hpp"

namespace mxr::render {

enum class Shape { Cube, Sphere, Arrow, Plane, Axes, Mesh };

struct SceneObject {
  std::string name;
  Shape shape = Shape::Cube;
  std::string mesh;  // OBJ path, for Shape::Mesh
  int marker = -1;   // -1: fixed in the camera frame
  glm::dvec3 offset{0.0};
  glm::dvec3 rotation_deg{0.0};
  glm::dvec3 scale{1.0};
  glm::vec3 colour{0.8f, 0.8f, 0.8f};
  glm::vec3 highlight{1.0f, 0.9f, 0.1f};
  bool lit = true;

  // Object frame -> parent frame (marker or camera): translate * rotate * scale.
  glm::dmat4 local() const;
};

// Parses and checks the `objects` param; throws mxr::Error naming the object and field
// ("objects[2].shape: must be one of cube, sphere, ... (got "cone")"). Mesh files must exist.
std::vector<SceneObject> parse_scene(const json& objects, const std::string& base_dir = "");

// The same checks as a spec rule: "" when fine, else the message.
std::string check_scene(const json& objects, const std::string& base_dir = "");

}  // namespace mxr::render
