// Param parsers: the input, as JSON, is given to every param of every built-in node type
// (the spec's checks), and to the parsers that json params meet in open(): the `scene` of
// render.scene and interact.collision, and the marker nodes' `tag_size`. Properties: a value
// the loader accepts (the param's checks, then the spec's rules) is one its node's parser
// accepts, and what the parser makes of it is what the value says.
#include <cmath>
#include <limits>
#include <set>

#include "fuzz/fuzz.hpp"
#include "nodes/marker/pose_params.hpp"
#include "nodes/register_all.hpp"
#include "nodes/scene.hpp"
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

bool in_unit(const cv::Vec3f& c) {
  for (int i = 0; i < 3; ++i)
    if (!(c[i] >= 0 && c[i] <= 1)) return false;
  return true;
}

// A scene list as render.scene and interact.collision take it in `scene` (a path names a
// file: not fuzzed here, its objects go through the same parser).
void check_scene(const json& v) {
  if (!v.is_array()) return;
  const bool render_accepts = accepts("render.scene", "scene", v);
  FUZZ_CHECK(render_accepts == accepts("interact.collision", "scene", v),
             "scene: render.scene and interact.collision judge one list differently");
  mxr::Scene scene;
  try {
    scene = mxr::load_scene(v);
  } catch (const mxr::Error&) {
    FUZZ_CHECK(!render_accepts, "scene: the spec accepts what load_scene rejects");
    return;
  }
  FUZZ_CHECK(render_accepts, "scene: load_scene accepts what the spec rejects");
  FUZZ_CHECK(scene.objects.size() == v.size(), "load_scene: one object per element");
  std::set<std::string> names;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& o = scene.objects[i];
    FUZZ_CHECK(!o.name.empty() && names.insert(o.name).second, "load_scene: names are unique and not empty");
    FUZZ_CHECK(o.name == v[i]["name"].get<std::string>(), "load_scene: the name given");
    FUZZ_CHECK(o.marker == (v[i].contains("marker") ? v[i]["marker"].get<std::int64_t>() : -1), "load_scene: the marker given");
    if (o.shape == mxr::SceneShape::Axes)
      FUZZ_CHECK(o.length > 0 && !o.collide, "load_scene: axes have a length and are never touched");
    else
      FUZZ_CHECK(o.half[0] > 0 && o.half[1] > 0 && o.half[2] >= 0, "load_scene: half extents > 0");
    if (o.shape == mxr::SceneShape::Sphere) FUZZ_CHECK(o.radius > 0 && o.half[2] == o.radius, "load_scene: a sphere's box is its radius");
    FUZZ_CHECK(in_unit(o.colour) && in_unit(o.highlight), "load_scene: colours in 0..1");
    FUZZ_CHECK((o.shape == mxr::SceneShape::Mesh) == !o.mesh.empty(), "load_scene: a mesh path for meshes only");
    for (const mxr::Reaction& r : o.while_touched) {
      FUZZ_CHECK(r.target >= 0 && r.target < static_cast<int>(scene.objects.size()), "load_scene: a reaction's target is an object");
      if (r.kind == mxr::Reaction::Kind::Turn) FUZZ_CHECK(std::abs(cv::norm(r.axis) - 1) < 1e-9, "load_scene: a unit turn axis");
    }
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
  check_tag_size(*value);
  return 0;
}
