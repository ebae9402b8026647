#include "nodes/interact/collision.hpp"

#include <cmath>
#include <limits>
#include <optional>
#include <set>

#include "runtime/json_pos.hpp"

namespace mxr {

namespace {

const std::set<std::string> kFields = {"name", "marker", "offset", "radius"};

CollisionObject parse_object(const json& o, std::size_t index) {
  const std::string where = "objects[" + std::to_string(index) + "]";
  if (!o.is_object()) throw Error(where + ": must be an object (got " + show_json(o) + ")");
  for (const auto& [key, value] : o.items())
    if (!kFields.count(key)) throw Error(where + ": unknown field \"" + key + "\"");
  CollisionObject obj;
  if (!o.contains("name") || !o["name"].is_string() || o["name"].get<std::string>().empty())
    throw Error(where + ".name: required, a non-empty string");
  obj.name = o["name"].get<std::string>();
  if (o.contains("marker")) {
    const std::optional<int> id = json_int(o["marker"], 0, std::numeric_limits<int>::max());
    if (!id) throw Error(where + ".marker: must be a marker id >= 0 (got " + show_json(o["marker"]) + ")");
    obj.marker = *id;
  }
  if (o.contains("offset")) {
    const json& v = o["offset"];
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
      throw Error(where + ".offset: must be [x, y, z] in metres (got " + show_json(v) + ")");
    obj.offset = {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  }
  if (!o.contains("radius") || !o["radius"].is_number() || o["radius"].get<double>() <= 0)
    throw Error(where + ".radius: required, a bounding-sphere radius > 0 in metres" +
                (o.contains("radius") ? " (got " + show_json(o["radius"]) + ")" : std::string()));
  obj.radius = o["radius"].get<double>();
  return obj;
}

}  // namespace

std::vector<CollisionObject> parse_collision_objects(const json& objects) {
  if (!objects.is_array()) throw Error("objects: must be an array of objects (got " + show_json(objects) + ")");
  std::vector<CollisionObject> out;
  std::set<std::string> names;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    out.push_back(parse_object(objects[i], i));
    if (!names.insert(out.back().name).second)
      throw Error("objects[" + std::to_string(i) + "].name: \"" + out.back().name +
                  "\" is used twice (events name objects, so names are unique)");
  }
  return out;
}

std::string check_collision_objects(const json& objects) {
  try {
    parse_collision_objects(objects);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::optional<cv::Vec3d> object_centre(const CollisionObject& object, const Markers& markers) {
  if (object.marker < 0) return object.offset;
  for (const Marker& m : markers)
    if (m.id == object.marker && m.has_pose) return m.rotation * object.offset + m.translation;
  return std::nullopt;
}

Contact nearest_sphere(const CollisionObject& object, const Spheres3d& spheres,
                       const Markers& markers) {
  Contact best{-1, std::numeric_limits<double>::quiet_NaN()};
  const std::optional<cv::Vec3d> centre = object_centre(object, markers);
  if (!centre) return best;
  for (std::size_t i = 0; i < spheres.size(); ++i) {
    const cv::Vec3d c(spheres[i].centre.x, spheres[i].centre.y, spheres[i].centre.z);
    const double gap = cv::norm(c - *centre) - spheres[i].radius - object.radius;
    if (best.sphere < 0 || gap < best.distance) best = {static_cast<int>(i), gap};
  }
  return best;
}

void collision_events(const std::vector<CollisionObject>& objects, const Spheres3d& spheres,
                      const Markers& markers, double margin, std::vector<bool>& touching,
                      Events& events) {
  touching.resize(objects.size(), false);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Contact c = nearest_sphere(objects[i], spheres, markers);
    const bool now = c.sphere >= 0 && c.distance <= margin;
    if (now || touching[i])
      events.push_back({now ? (touching[i] ? "stay" : "enter") : "exit", objects[i].name, c.sphere,
                        c.distance});
    touching[i] = now;
  }
}

NodeSpec CollisionDetector::spec() {
  return NodeSpec("interact.collision",
                  "Hand spheres against virtual objects' bounding spheres: enter / stay / exit")
      .input(kSpheres, "spheres3d", "hand bounding spheres, camera frame")
      .optional_input(kMarkers, "markers", "marker poses that carry the objects")
      .output(kEvents, "events", "enter / stay / exit per touched object")
      .param(kObjects, json::array(),
             "virtual objects: [{name, marker?, offset [x,y,z] m, radius m}]")
      .check(check_collision_objects)
      .param(kMargin, 0.0,
             "touching when the gap between the spheres is at most this")
      .unit("m");
}

void CollisionDetector::open(const Params& params, OpenContext& ctx) {
  (void)ctx;
  objects_ = parse_collision_objects(params.get(kObjects));
  margin_ = params.get(kMargin);
  touching_.assign(objects_.size(), false);
}

void CollisionDetector::process(Context& ctx) {
  static const Markers kNone;
  const Markers* markers = ctx.get(kMarkers);
  Events events;  // a few entries: the packet owns a fresh vector each frame
  collision_events(objects_, ctx.in(kSpheres), markers ? *markers : kNone, margin_, touching_,
                   events);
  ctx.emit(kEvents, std::move(events));
}

}  // namespace mxr
