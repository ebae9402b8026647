// Param parsers: the input, as JSON, is given to every param of every built-in node type
// (the spec's checks), and to the parsers that json params meet in open(): render.scene
// and interact.collision `objects`, and the marker nodes' `tag_size`. Properties: a value
// the loader accepts (the param's checks, then the spec's rules) is one its node's parser
// accepts, and what the parser makes of it is what the value says.
#include <cmath>
#include <limits>
#include <set>

#include "fuzz/fuzz.hpp"
#include "nodes/interact/collision.hpp"
#include "nodes/marker/pose_params.hpp"
#include "nodes/register_all.hpp"
#include "render/scene.hpp"
#include "runtime/graph.hpp"
#include "runtime/json_pos.hpp"

namespace {

using mxr::json;

// Whether the loader takes `v` for this one param: its own checks, then the spec's rules.
bool accepts(const std::string& type, const std::string& name, const json& v) {
  std::vector<mxr::Diagnostic> problems;
  mxr::validate_params(mxr::builtin_registry().find(type)->spec, json{{name, v}}, "", problems);
  return problems.empty();
}

bool in_unit(const glm::vec3& c) {
  for (int i = 0; i < 3; ++i)
    if (!(c[i] >= 0 && c[i] <= 1)) return false;
  return true;
}

void check_scene(const json& v) {
  const bool accepted = accepts("render.scene", "objects", v);
  std::vector<mxr::render::SceneObject> scene;
  try {
    scene = mxr::render::parse_scene(v);
  } catch (const mxr::Error&) {
    FUZZ_CHECK(!accepted, "render.scene objects: the spec accepts what parse_scene rejects");
    return;
  }
  FUZZ_CHECK(accepted, "render.scene objects: parse_scene accepts what the spec rejects");
  FUZZ_CHECK(scene.size() == v.size(), "parse_scene: one object per element");
  std::set<std::string> names;
  for (std::size_t i = 0; i < scene.size(); ++i) {
    const auto& o = scene[i];
    FUZZ_CHECK(!o.name.empty() && names.insert(o.name).second, "parse_scene: names are unique and not empty");
    FUZZ_CHECK(o.name == v[i]["name"].get<std::string>(), "parse_scene: the name given");
    FUZZ_CHECK(o.marker >= -1, "parse_scene: marker -1 or an id");
    FUZZ_CHECK(o.marker == (v[i].contains("marker") ? v[i]["marker"].get<std::int64_t>() : -1), "parse_scene: the marker given");
    FUZZ_CHECK(o.scale.x > 0 && o.scale.y > 0 && o.scale.z > 0, "parse_scene: scale > 0");
    FUZZ_CHECK(in_unit(o.colour) && in_unit(o.highlight), "parse_scene: colours in 0..1");
    FUZZ_CHECK((o.shape == mxr::render::Shape::Mesh) == !o.mesh.empty(), "parse_scene: a mesh path for meshes only");
  }
}

void check_collision(const json& v) {
  const bool accepted = accepts("interact.collision", "objects", v);
  std::vector<mxr::CollisionObject> objects;
  try {
    objects = mxr::parse_collision_objects(v);
  } catch (const mxr::Error&) {
    FUZZ_CHECK(!accepted, "collision objects: the spec accepts what parse_collision_objects rejects");
    return;
  }
  FUZZ_CHECK(accepted, "collision objects: parse_collision_objects accepts what the spec rejects");
  FUZZ_CHECK(objects.size() == v.size(), "parse_collision_objects: one object per element");
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const auto& o = objects[i];
    FUZZ_CHECK(!o.name.empty() && names.insert(o.name).second, "parse_collision_objects: unique names");
    FUZZ_CHECK(o.radius > 0 && o.radius == v[i]["radius"].get<double>(), "parse_collision_objects: the radius given");
    FUZZ_CHECK(o.marker == (v[i].contains("marker") ? v[i]["marker"].get<std::int64_t>() : -1),
               "parse_collision_objects: the marker given");
  }
}

void check_tag_size(const json& v) {
  for (const char* type : {"marker.apriltag", "marker.aruco"}) {
    if (!accepts(type, "tag_size", v)) continue;
    const mxr::marker::TagSizes sizes(v);
    if (v.is_number()) {
      FUZZ_CHECK(sizes.of(0) == v.get<double>() && sizes.of(12345) == v.get<double>(), "tag_size: one size for all");
      continue;
    }
    double fallback = 0;
    if (v.contains("default")) fallback = v["default"].get<double>();
    for (const auto& [key, size] : v.items()) {
      if (key == "default") continue;
      FUZZ_CHECK(sizes.of(std::stoi(key)) == size.get<double>(), "tag_size: the size given for id " + key);
    }
    // An id no key names gets the default (the keys hold at most 9 digits).
    FUZZ_CHECK(sizes.of(1000000000) == fallback, "tag_size: the default for other ids");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mxr::JsonSyntaxError error;
  const std::optional<json> value =
      mxr::parse_json(std::string_view(reinterpret_cast<const char*>(data), size), error);
  if (!value) return 0;
  for (const mxr::NodeType* t : mxr::builtin_registry().all())
    for (const mxr::ParamSpec& p : t->spec.params) (void)p.validate(*value);
  check_scene(*value);
  check_collision(*value);
  check_tag_size(*value);
  return 0;
}
