#include "nodes/scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "runtime/json_pos.hpp"

namespace mxr {

namespace {

const std::vector<std::pair<std::string, SceneShape>> kShapes = {
    {"sphere", SceneShape::Sphere}, {"box", SceneShape::Box},   {"cube", SceneShape::Cube},
    {"arrow", SceneShape::Arrow},   {"plane", SceneShape::Plane}, {"mesh", SceneShape::Mesh},
    {"axes", SceneShape::Axes}};

const std::set<std::string> kFields = {"name",    "shape",     "mesh", "marker", "offset",
                                       "rotation", "radius",   "half", "length", "colour",
                                       "highlight", "lit",     "visible", "collide",
                                       "while_touched", "doc"};

std::string shape_names() {
  std::string names;
  for (const auto& [name, shape] : kShapes) names += (names.empty() ? "" : ", ") + name;
  return names;
}

// Where a scene's values came from, so an error names the file, line and column (a scene
// file) or the object and field (an inline list).
class Where {
 public:
  Where() = default;
  Where(std::string file, std::string_view text) : file_(std::move(file)), positions_(text) {}

  [[noreturn]] void fail(const std::string& label, const std::string& pointer,
                         const std::string& message) const {
    std::string at;
    if (positions_) {
      const TextPos p = positions_->at(pointer);
      at = file_ + ":" + std::to_string(p.line) + ":" + std::to_string(p.col) + ": ";
    }
    throw Error(at + label + ": " + message);
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::optional<JsonPositions> positions_;
};

// One object's fields: label "objects[2].half", pointer "/objects/2/half".
struct Field {
  const Where& where;
  std::string label, pointer;
  Field at(const std::string& key) const { return {where, label + "." + key, pointer + "/" + pointer_token(key)}; }
  Field at(std::size_t i) const {
    return {where, label + "[" + std::to_string(i) + "]", pointer + "/" + std::to_string(i)};
  }
  [[noreturn]] void fail(const std::string& message) const { where.fail(label, pointer, message); }
};

cv::Vec3d vec3(const json& v, const Field& f, const char* what) {
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
    f.fail(std::string("must be ") + what + " (got " + show_json(v) + ")");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

cv::Vec3f colour(const json& v, const Field& f) {
  const cv::Vec3d c = vec3(v, f, "[r, g, b] in 0..1");
  for (int i = 0; i < 3; ++i)
    if (c[i] < 0 || c[i] > 1) f.fail("colour components are RGB in 0..1 (got " + show_json(v) + ")");
  return cv::Vec3f(c);
}

double positive(const json& v, const Field& f, const char* what) {
  if (!v.is_number() || v.get<double>() <= 0) f.fail(std::string("must be ") + what + " > 0 m (got " + show_json(v) + ")");
  return v.get<double>();
}

bool flag(const json& v, const Field& f) {
  if (!v.is_boolean()) f.fail("must be true or false (got " + show_json(v) + ")");
  return v.get<bool>();
}

cv::Vec3d half_extents(const json& v, SceneShape shape, const Field& f) {
  if (shape == SceneShape::Cube && v.is_number()) {
    const double h = positive(v, f, "a half edge");
    return {h, h, h};
  }
  if (shape == SceneShape::Plane && v.is_array() && v.size() == 2) {
    const cv::Vec3d h = vec3(json::array({v[0], v[1], 0}), f, "[hx, hy] > 0 m");
    if (h[0] <= 0 || h[1] <= 0) f.fail("must be [hx, hy] > 0 m (got " + show_json(v) + ")");
    return h;
  }
  const cv::Vec3d h = vec3(v, f, "[hx, hy, hz] > 0 m");
  const bool flat_ok = shape == SceneShape::Plane;  // a plane's hz may be 0
  if (h[0] <= 0 || h[1] <= 0 || h[2] < 0 || (h[2] == 0 && !flat_ok))
    f.fail("must be [hx, hy, hz] > 0 m (got " + show_json(v) + ")");
  if (shape == SceneShape::Cube && (h[0] != h[1] || h[1] != h[2]))
    f.fail("a cube's half extents are equal (got " + show_json(v) + "); use shape \"box\"");
  return h;
}

SceneObject parse_object(const json& o, const Field& f, const std::filesystem::path& folder) {
  if (!o.is_object()) f.fail("must be an object (got " + show_json(o) + ")");
  for (const auto& [key, value] : o.items())
    if (!kFields.count(key)) f.at(key).fail("unknown field \"" + key + "\"");

  SceneObject obj;
  if (!o.contains("name") || !o["name"].is_string() || o["name"].get<std::string>().empty())
    f.at("name").fail("required, a non-empty string");
  obj.name = o["name"].get<std::string>();

  if (!o.contains("shape") || !o["shape"].is_string()) f.at("shape").fail("required, one of " + shape_names());
  const std::string shape = o["shape"].get<std::string>();
  const auto it = std::find_if(kShapes.begin(), kShapes.end(), [&](const auto& s) { return s.first == shape; });
  if (it == kShapes.end()) f.at("shape").fail("must be one of " + shape_names() + " (got \"" + shape + "\")");
  obj.shape = it->second;

  if (obj.shape == SceneShape::Mesh) {
    if (!o.contains("mesh") || !o["mesh"].is_string())
      f.at("mesh").fail("shape \"mesh\" needs the path of an OBJ file");
    const std::filesystem::path mesh = folder / o["mesh"].get<std::string>();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(mesh, ec))
      f.at("mesh").fail("no such file \"" + mesh.string() + "\"" +
                        (folder.empty() ? " (relative to " + std::filesystem::current_path().string() + ")" : ""));
    obj.mesh = mesh.string();
  } else if (o.contains("mesh")) {
    f.at("mesh").fail("only for shape \"mesh\" (shape is \"" + shape + "\")");
  }

  const bool sphere = obj.shape == SceneShape::Sphere, axes = obj.shape == SceneShape::Axes;
  if (sphere) {
    if (!o.contains("radius")) f.at("radius").fail("required for a sphere, metres");
    obj.radius = positive(o["radius"], f.at("radius"), "a radius");
    obj.half = {obj.radius, obj.radius, obj.radius};
  } else if (o.contains("radius")) {
    f.at("radius").fail("only for shape \"sphere\"; give \"half\" extents for a " + shape);
  }
  if (axes) {
    if (!o.contains("length")) f.at("length").fail("required for axes, metres");
    obj.length = positive(o["length"], f.at("length"), "a length");
    obj.collide = false;
  } else if (o.contains("length")) {
    f.at("length").fail("only for shape \"axes\"");
  }
  if (!sphere && !axes) {
    if (!o.contains("half")) f.at("half").fail("required for a " + shape + ": half extents [hx, hy, hz] in metres");
    obj.half = half_extents(o["half"], obj.shape, f.at("half"));
  } else if (o.contains("half")) {
    f.at("half").fail(std::string("not for shape \"") + shape + "\" (" + (sphere ? "give \"radius\"" : "give \"length\"") + ")");
  }

  if (o.contains("marker")) {
    const std::optional<int> id = json_int(o["marker"], 0, std::numeric_limits<int>::max());
    if (!id) f.at("marker").fail("must be a marker id >= 0 (got " + show_json(o["marker"]) + ")");
    obj.marker = *id;
  }
  if (o.contains("offset")) obj.offset = vec3(o["offset"], f.at("offset"), "[x, y, z] in metres");
  if (o.contains("rotation")) obj.rotation_deg = vec3(o["rotation"], f.at("rotation"), "[rx, ry, rz] in degrees");
  if (o.contains("colour")) obj.colour = colour(o["colour"], f.at("colour"));
  if (o.contains("highlight")) obj.highlight = colour(o["highlight"], f.at("highlight"));
  if (o.contains("lit")) obj.lit = flag(o["lit"], f.at("lit"));
  if (o.contains("visible")) obj.visible = flag(o["visible"], f.at("visible"));
  if (o.contains("collide")) {
    obj.collide = flag(o["collide"], f.at("collide"));
    if (obj.collide && axes) f.at("collide").fail("axes are drawn, never touched");
  }
  if (o.contains("doc") && !o["doc"].is_string()) f.at("doc").fail("must be a string");
  return obj;
}

const std::set<std::string> kReactionFields = {"target", "turn", "colour", "show"};

Reaction parse_reaction(const json& r, const Field& f, const Scene& scene) {
  if (!r.is_object()) f.fail("must be an object {\"target\": name, \"turn\" | \"colour\" | \"show\": ...}");
  for (const auto& [key, value] : r.items())
    if (!kReactionFields.count(key)) f.at(key).fail("unknown field \"" + key + "\" (expected target, turn, colour or show)");
  Reaction out;
  if (!r.contains("target") || !r["target"].is_string()) f.at("target").fail("required, the name of an object");
  out.target = scene.find(r["target"].get<std::string>());
  if (out.target < 0) f.at("target").fail("no object named \"" + r["target"].get<std::string>() + "\" in the scene");
  const int kinds = static_cast<int>(r.contains("turn")) + r.contains("colour") + r.contains("show");
  if (kinds != 1) f.fail("give exactly one of turn, colour, show (got " + std::to_string(kinds) + ")");
  if (r.contains("turn")) {
    const json& t = r["turn"];
    const Field tf = f.at("turn");
    if (!t.is_object() || !t.contains("axis") || !t.contains("rate") || t.size() != 2)
      tf.fail("must be {\"axis\": [x, y, z], \"rate\": degrees per second} (got " + show_json(t) + ")");
    const cv::Vec3d axis = vec3(t["axis"], tf.at("axis"), "[x, y, z], not all 0");
    if (cv::norm(axis) == 0) tf.at("axis").fail("must not be [0, 0, 0]");
    if (!t["rate"].is_number()) tf.at("rate").fail("must be a number of degrees per second (got " + show_json(t["rate"]) + ")");
    out.kind = Reaction::Kind::Turn;
    out.axis = axis / cv::norm(axis);
    out.rate = t["rate"].get<double>();
  } else if (r.contains("colour")) {
    out.kind = Reaction::Kind::Colour;
    out.colour = colour(r["colour"], f.at("colour"));
  } else {
    out.kind = Reaction::Kind::Show;
    out.show = flag(r["show"], f.at("show"));
  }
  return out;
}

Scene parse_objects(const json& objects, const Field& list, const std::filesystem::path& folder) {
  if (!objects.is_array()) list.fail("must be an array of objects (got " + show_json(objects) + ")");
  Scene scene;
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    scene.objects.push_back(parse_object(objects[i], list.at(i), folder));
    if (!names.insert(scene.objects.back().name).second)
      list.at(i).at("name").fail("\"" + scene.objects.back().name + "\" is used twice (events name objects, so names are unique)");
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (!objects[i].contains("while_touched")) continue;
    const json& reactions = objects[i]["while_touched"];
    const Field rf = list.at(i).at("while_touched");
    if (!reactions.is_array()) rf.fail("must be a list of reactions");
    if (!scene.objects[i].collide && !reactions.empty()) rf.fail("an object that is never touched (collide: false) has no reactions");
    for (std::size_t k = 0; k < reactions.size(); ++k)
      scene.objects[i].while_touched.push_back(parse_reaction(reactions[k], rf.at(k), scene));
  }
  return scene;
}

Scene load_scene_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("scene file '" + path + "' cannot be opened (relative to " +
                       std::filesystem::current_path().string() + ")");
  std::ostringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  JsonSyntaxError syntax;
  const std::optional<json> parsed = parse_json(s, syntax);
  if (!parsed) {
    const TextPos p = position_of(s, syntax.offset);
    throw Error(path + ":" + std::to_string(p.line) + ":" + std::to_string(p.col) + ": " + syntax.message);
  }
  const json& doc = *parsed;
  const Where where(path, s);
  const Field top{where, "scene", ""};
  if (!doc.is_object()) top.fail("a scene file is a JSON object {\"format\": \"mxr.scene\", \"version\": 1, \"objects\": [...]}");
  for (const auto& [key, value] : doc.items())
    if (key != "$schema" && key != "format" && key != "version" && key != "name" && key != "doc" && key != "objects")
      top.at(key).fail("unknown key '" + key + "' (expected format, version, name, doc, objects)");
  if (doc.value("format", json()) != json("mxr.scene"))
    top.at("format").fail("expected \"mxr.scene\", got " + (doc.contains("format") ? show_json(doc["format"]) : std::string("nothing")));
  if (doc.value("version", json()) != json(1))
    top.at("version").fail("expected version 1, got " + (doc.contains("version") ? show_json(doc["version"]) : std::string("nothing")));
  if (!doc.contains("objects")) top.fail("missing key 'objects'");
  return parse_objects(doc["objects"], Field{where, "objects", "/objects"},
                       std::filesystem::path(path).parent_path());
}

cv::Matx33d axis_angle(const cv::Vec3d& axis, double degrees) {
  cv::Matx33d R;
  cv::Rodrigues(axis * (degrees * CV_PI / 180), R);
  return R;
}

}  // namespace

const char* to_string(SceneShape shape) {
  for (const auto& [name, s] : kShapes)
    if (s == shape) return name.c_str();
  return "?";
}

cv::Matx33d SceneObject::rotation() const {
  return axis_angle({0, 0, 1}, rotation_deg[2]) * axis_angle({0, 1, 0}, rotation_deg[1]) *
         axis_angle({1, 0, 0}, rotation_deg[0]);
}

int Scene::find(const std::string& name) const {
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].name == name) return static_cast<int>(i);
  return -1;
}

Scene load_scene(const json& value, const std::string& base_dir) {
  if (value.is_string()) return load_scene_file(resolve_input_path(value.get<std::string>(), base_dir));
  const Where inline_list;
  return parse_objects(value, Field{inline_list, "objects", ""}, base_dir);
}

std::string check_scene_param(const json& value, const std::string& base_dir) {
  if (!value.is_string() && !value.is_array())
    return "expected a scene file (a path) or a list of objects, got " + show_json(value);
  try {
    load_scene(value, base_dir);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

SceneState initial_state(std::shared_ptr<const Scene> scene) {
  SceneState state;
  state.objects.resize(scene->objects.size());
  for (std::size_t i = 0; i < scene->objects.size(); ++i) {
    state.objects[i].visible = scene->objects[i].visible;
    state.objects[i].colour = scene->objects[i].colour;
  }
  state.scene = std::move(scene);
  return state;
}

void place_objects(const Markers& markers, SceneState& state) {
  const Scene& scene = *state.scene;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    ObjectState& s = state.objects[i];
    cv::Matx33d R_parent = cv::Matx33d::eye();
    cv::Vec3d t_parent(0, 0, 0);
    s.seen = o.marker < 0;
    for (const Marker& m : markers)
      if (o.marker >= 0 && m.id == o.marker && m.has_pose) {
        R_parent = m.rotation;
        t_parent = m.translation;
        s.seen = true;
        break;
      }
    s.rotation = R_parent * s.turn * o.rotation();
    s.position = R_parent * o.offset + t_parent;
  }
}

double sphere_gap(const SceneObject& object, const ObjectState& state, const cv::Point3d& centre,
                  double radius) {
  const cv::Vec3d d = cv::Vec3d(centre.x, centre.y, centre.z) - state.position;
  if (object.shape == SceneShape::Sphere) return cv::norm(d) - object.radius - radius;
  // The centre in the box's frame; the nearest point of the box is the clamped one.
  const cv::Vec3d p = state.rotation.t() * d;
  const cv::Vec3d& h = object.half;
  cv::Vec3d outside;
  double inside = 1e300;
  for (int k = 0; k < 3; ++k) {
    outside[k] = std::max(std::abs(p[k]) - h[k], 0.0);
    inside = std::min(inside, h[k] - std::abs(p[k]));
  }
  const double out = cv::norm(outside);
  return (out > 0 ? out : -inside) - radius;
}

void apply_reactions(double dt, SceneState& state) {
  const Scene& scene = *state.scene;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    ObjectState& s = state.objects[i];
    s.visible = scene.objects[i].visible;
    s.colour = s.touched ? scene.objects[i].highlight : scene.objects[i].colour;
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    if (!state.objects[i].touched) continue;
    for (const Reaction& r : scene.objects[i].while_touched) {
      ObjectState& target = state.objects[static_cast<std::size_t>(r.target)];
      switch (r.kind) {
        case Reaction::Kind::Turn: target.turn = axis_angle(r.axis, r.rate * dt) * target.turn; break;
        case Reaction::Kind::Colour: target.colour = r.colour; break;
        case Reaction::Kind::Show: target.visible = r.show; break;
      }
    }
  }
}

json to_json(const SceneState& state) {
  json out = json::array();
  for (std::size_t i = 0; i < state.objects.size(); ++i) {
    const ObjectState& s = state.objects[i];
    cv::Vec3d rvec;
    cv::Rodrigues(s.rotation, rvec);
    out.push_back({{"name", state.scene ? state.scene->objects[i].name : std::to_string(i)},
                   {"seen", s.seen},
                   {"visible", s.visible},
                   {"touched", s.touched},
                   {"position", {s.position[0], s.position[1], s.position[2]}},
                   {"rvec", {rvec[0], rvec[1], rvec[2]}},
                   {"colour", {s.colour[0], s.colour[1], s.colour[2]}}});
  }
  return out;
}

}  // namespace mxr
