#include "render/scene.hpp"

#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <optional>
#include <set>

#include "runtime/error.hpp"
#include "runtime/json_pos.hpp"
#include "runtime/params.hpp"

namespace mxr::render {

namespace {

const std::vector<std::pair<std::string, Shape>> kShapes = {
    {"cube", Shape::Cube}, {"sphere", Shape::Sphere}, {"arrow", Shape::Arrow},
    {"plane", Shape::Plane}, {"axes", Shape::Axes},   {"mesh", Shape::Mesh}};

const std::set<std::string> kFields = {"name",  "shape",  "mesh",   "marker",    "offset",
                                       "rotation", "scale", "colour", "highlight", "lit"};

std::string shape_names() {
  std::string names;
  for (const auto& [name, shape] : kShapes) names += (names.empty() ? "" : ", ") + name;
  return names;
}

glm::dvec3 vec3_field(const json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 3)
    throw Error(where + ": must be an array of 3 numbers (got " + show_json(v) + ")");
  glm::dvec3 out;
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) throw Error(where + ": must be an array of 3 numbers (got " + show_json(v) + ")");
    out[i] = v[i].get<double>();
  }
  return out;
}

glm::vec3 colour_field(const json& v, const std::string& where) {
  const glm::dvec3 c = vec3_field(v, where);
  for (int i = 0; i < 3; ++i)
    if (c[i] < 0 || c[i] > 1)
      throw Error(where + ": colour components are RGB in 0..1 (got " + show_json(v) + ")");
  return glm::vec3(c);
}

SceneObject parse_object(const json& o, std::size_t index, const std::string& base_dir) {
  const std::string where = "objects[" + std::to_string(index) + "]";
  if (!o.is_object()) throw Error(where + ": must be an object (got " + show_json(o) + ")");
  for (const auto& [key, value] : o.items())
    if (!kFields.count(key)) throw Error(where + ": unknown field \"" + key + "\"");

  SceneObject obj;
  if (!o.contains("name") || !o["name"].is_string() || o["name"].get<std::string>().empty())
    throw Error(where + ".name: required, a non-empty string");
  obj.name = o["name"].get<std::string>();

  if (!o.contains("shape") || !o["shape"].is_string())
    throw Error(where + ".shape: required, one of " + shape_names());
  const std::string shape = o["shape"].get<std::string>();
  bool known = false;
  for (const auto& [name, s] : kShapes)
    if (name == shape) {
      obj.shape = s;
      known = true;
    }
  if (!known)
    throw Error(where + ".shape: must be one of " + shape_names() + " (got \"" + shape + "\")");

  if (obj.shape == Shape::Mesh) {
    if (!o.contains("mesh") || !o["mesh"].is_string())
      throw Error(where + ".mesh: shape \"mesh\" needs the path of an OBJ file");
    obj.mesh = resolve_input_path(o["mesh"].get<std::string>(), base_dir);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(obj.mesh, ec))
      throw Error(where + ".mesh: no such file \"" + obj.mesh + "\"");
  } else if (o.contains("mesh")) {
    throw Error(where + ".mesh: only for shape \"mesh\" (shape is \"" + shape + "\")");
  }

  if (o.contains("marker")) {
    const std::optional<int> id = json_int(o["marker"], 0, std::numeric_limits<int>::max());
    if (!id) throw Error(where + ".marker: must be a marker id >= 0 (got " + show_json(o["marker"]) + ")");
    obj.marker = *id;
  }
  if (o.contains("offset")) obj.offset = vec3_field(o["offset"], where + ".offset");
  if (o.contains("rotation")) obj.rotation_deg = vec3_field(o["rotation"], where + ".rotation");
  if (o.contains("scale")) {
    const json& s = o["scale"];
    obj.scale = s.is_number() ? glm::dvec3(s.get<double>()) : vec3_field(s, where + ".scale");
    if (obj.scale.x <= 0 || obj.scale.y <= 0 || obj.scale.z <= 0)
      throw Error(where + ".scale: must be > 0 (got " + show_json(s) + ")");
  }
  if (o.contains("colour")) obj.colour = colour_field(o["colour"], where + ".colour");
  if (o.contains("highlight")) obj.highlight = colour_field(o["highlight"], where + ".highlight");
  if (o.contains("lit")) {
    if (!o["lit"].is_boolean()) throw Error(where + ".lit: must be true or false");
    obj.lit = o["lit"].get<bool>();
  }
  return obj;
}

}  // namespace

glm::dmat4 SceneObject::local() const {
  glm::dmat4 M = glm::translate(glm::dmat4(1.0), offset);
  M = glm::rotate(M, glm::radians(rotation_deg.z), glm::dvec3(0, 0, 1));
  M = glm::rotate(M, glm::radians(rotation_deg.y), glm::dvec3(0, 1, 0));
  M = glm::rotate(M, glm::radians(rotation_deg.x), glm::dvec3(1, 0, 0));
  return glm::scale(M, scale);
}

std::vector<SceneObject> parse_scene(const json& objects, const std::string& base_dir) {
  if (!objects.is_array()) throw Error("objects: must be an array of objects (got " + show_json(objects) + ")");
  std::vector<SceneObject> scene;
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    scene.push_back(parse_object(objects[i], i, base_dir));
    if (!names.insert(scene.back().name).second)
      throw Error("objects[" + std::to_string(i) + "].name: \"" + scene.back().name +
                  "\" is used twice (events name objects, so names are unique)");
  }
  return scene;
}

std::string check_scene(const json& objects, const std::string& base_dir) {
  try {
    parse_scene(objects, base_dir);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace mxr::render
