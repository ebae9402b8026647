#include "nodes/types.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "nodes/scene.hpp"

namespace mxr {

double Rig::baseline() const {
  if (P2.empty() || focal() == 0) return 0;
  return std::abs(P2.at<double>(0, 3)) / focal();
}

namespace {

json mat_values(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  json rows = json::array();
  for (int r = 0; r < d.rows; ++r) {
    json row = json::array();
    for (int c = 0; c < d.cols * d.channels(); ++c) row.push_back(d.at<double>(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

json point(cv::Point2f p) { return json::array({p.x, p.y}); }

}  // namespace

namespace {

std::string type_name(const cv::Mat& m) {
  static const char* depths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  return std::string(depths[m.depth()]) + "C" + std::to_string(m.channels());
}

}  // namespace

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string describe(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " CV_" + type_name(m);
}

json to_json(const cv::Mat& m) {
  json j = {{"rows", m.rows}, {"cols", m.cols}, {"type", type_name(m)}};
  if (!m.empty()) {
    cv::Scalar mean = cv::mean(m);
    j["mean"] = json::array();
    for (int c = 0; c < m.channels() && c < 4; ++c) j["mean"].push_back(mean[c]);
  }
  return j;
}

json to_json(const Rig& rig) {
  return {{"image_size", {rig.image_size.width, rig.image_size.height}},
          {"K1", mat_values(rig.K1)},
          {"K2", mat_values(rig.K2)},
          {"T", mat_values(rig.T)},
          {"focal", rig.focal()},
          {"baseline", rig.baseline()},
          {"rms", rig.rms}};
}

json to_json(const Blobs2d& blobs) {
  json out = json::array();
  for (const Blob2d& b : blobs)
    out.push_back({{"bbox", {b.bbox.x, b.bbox.y, b.bbox.width, b.bbox.height}},
                   {"ellipse",
                    {{"centre", point(b.ellipse.center)},
                     {"size", {b.ellipse.size.width, b.ellipse.size.height}},
                     {"angle", b.ellipse.angle}}},
                   {"centre", point(b.centre)},
                   {"area", b.area}});
  return out;
}

json to_json(const Spheres3d& spheres) {
  json out = json::array();
  for (const Sphere3d& s : spheres)
    out.push_back({{"centre", {s.centre.x, s.centre.y, s.centre.z}},
                   {"radius", s.radius},
                   {"blob", s.blob}});
  return out;
}

json to_json(const Markers& markers) {
  json out = json::array();
  for (const Marker& m : markers) {
    json corners = json::array();
    for (const auto& c : m.corners) corners.push_back(point(c));
    json j = {{"id", m.id},
              {"family", m.family},
              {"corners", corners},
              {"centre", point(m.centre)},
              {"hamming", m.hamming},
              {"decision_margin", m.decision_margin}};
    if (m.has_pose) {
      json r = json::array();
      for (int i = 0; i < 3; ++i)
        r.push_back({m.rotation(i, 0), m.rotation(i, 1), m.rotation(i, 2)});
      j["rotation"] = r;
      j["translation"] = {m.translation[0], m.translation[1], m.translation[2]};
      j["reprojection_error"] = m.reprojection_error;
    }
    out.push_back(std::move(j));
  }
  return out;
}

json to_json(const Events& events) {
  json out = json::array();
  for (const Event& e : events)
    out.push_back({{"kind", e.kind},
                   {"object", e.object},
                   {"sphere", e.sphere},
                   {"distance", e.distance}});
  return out;
}

namespace {

// Reading a JSON view back, each value with its JSON pointer for the message.
[[noreturn]] void wrong(const std::string& where, const std::string& expected, const json& got) {
  throw Error((where.empty() ? "/" : where) + ": expected " + expected + ", got " + got.dump());
}

const json& array_of(const json& j, const std::string& where, std::size_t n = 0) {
  if (!j.is_array() || (n > 0 && j.size() != n))
    wrong(where, n > 0 ? "an array of " + std::to_string(n) + " numbers" : "an array", j);
  return j;
}

double number(const json& j, const std::string& where) {
  if (!j.is_number()) wrong(where, "a number", j);
  return j.get<double>();
}

int integer(const json& j, const std::string& where) {
  if (!j.is_number_integer() || j.get<std::int64_t>() < std::numeric_limits<int>::min() ||
      j.get<std::int64_t>() > std::numeric_limits<int>::max())
    wrong(where, "an integer", j);
  return j.get<int>();
}

template <std::size_t N>
std::array<double, N> numbers(const json& j, const std::string& where) {
  array_of(j, where, N);
  std::array<double, N> out;
  for (std::size_t i = 0; i < N; ++i) out[i] = number(j[i], where + "/" + std::to_string(i));
  return out;
}

cv::Point2f point_of(const json& j, const std::string& where) {
  auto [x, y] = numbers<2>(j, where);
  return {static_cast<float>(x), static_cast<float>(y)};
}

// One element of a list: an object with these fields, the required ones present.
struct Fields {
  const json& j;
  std::string where;

  Fields(const json& object, std::string at, std::initializer_list<const char*> known) : j(object), where(std::move(at)) {
    if (!j.is_object()) wrong(where, "an object", j);
    for (const auto& item : j.items()) {
      const std::string& key = item.key();  // not a structured binding: clang 14 cannot capture one
      if (std::none_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) {
        std::string names;
        for (const char* k : known) names += (names.empty() ? "" : ", ") + std::string(k);
        throw Error(where + ": unknown field \"" + key + "\" (the fields are " + names + ")");
      }
    }
  }
  bool has(const char* key) const { return j.contains(key); }
  const json& operator[](const char* key) const {
    if (!has(key)) throw Error(where + ": missing field \"" + key + "\"");
    return j[key];
  }
  std::string at(const char* key) const { return where + "/" + key; }
};

template <class T, class Item>
std::vector<T> list_of(const json& j, Item item) {
  array_of(j, "");
  std::vector<T> out;
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(item(j[i], "/" + std::to_string(i)));
  return out;
}

std::string text(const json& j, const std::string& where) {
  if (!j.is_string()) wrong(where, "a string", j);
  return j.get<std::string>();
}

}  // namespace

Blobs2d blobs2d_from_json(const json& j) {
  return list_of<Blob2d>(j, [](const json& item, const std::string& where) {
    Fields f(item, where, {"bbox", "ellipse", "centre", "area"});
    Blob2d b;
    auto box = numbers<4>(f["bbox"], f.at("bbox"));
    for (std::size_t i = 0; i < 4; ++i)
      if (box[i] != std::floor(box[i])) wrong(f.at("bbox"), "an array of 4 integers (x, y, width, height)", f["bbox"]);
    b.bbox = cv::Rect(static_cast<int>(box[0]), static_cast<int>(box[1]), static_cast<int>(box[2]), static_cast<int>(box[3]));
    Fields e(f["ellipse"], f.at("ellipse"), {"centre", "size", "angle"});
    auto size = numbers<2>(e["size"], e.at("size"));
    b.ellipse = cv::RotatedRect(point_of(e["centre"], e.at("centre")),
                                cv::Size2f(static_cast<float>(size[0]), static_cast<float>(size[1])),
                                static_cast<float>(number(e["angle"], e.at("angle"))));
    b.centre = point_of(f["centre"], f.at("centre"));
    b.area = number(f["area"], f.at("area"));
    return b;
  });
}

Spheres3d spheres3d_from_json(const json& j) {
  return list_of<Sphere3d>(j, [](const json& item, const std::string& where) {
    Fields f(item, where, {"centre", "radius", "blob"});
    Sphere3d s;
    auto [x, y, z] = numbers<3>(f["centre"], f.at("centre"));
    s.centre = {x, y, z};
    s.radius = number(f["radius"], f.at("radius"));
    if (f.has("blob")) s.blob = integer(f["blob"], f.at("blob"));
    return s;
  });
}

Markers markers_from_json(const json& j) {
  return list_of<Marker>(j, [](const json& item, const std::string& where) {
    Fields f(item, where, {"id", "family", "corners", "centre", "hamming", "decision_margin", "rotation",
                           "translation", "reprojection_error"});
    Marker m;
    m.id = integer(f["id"], f.at("id"));
    m.family = text(f["family"], f.at("family"));
    const json& corners = f["corners"];
    if (!corners.is_array() || corners.size() != 4) wrong(f.at("corners"), "an array of 4 points", corners);
    for (std::size_t i = 0; i < 4; ++i) m.corners[i] = point_of(corners[i], f.at("corners") + "/" + std::to_string(i));
    m.centre = point_of(f["centre"], f.at("centre"));
    if (f.has("hamming")) m.hamming = integer(f["hamming"], f.at("hamming"));
    if (f.has("decision_margin"))
      m.decision_margin = static_cast<float>(number(f["decision_margin"], f.at("decision_margin")));
    // A pose is rotation and translation together, as to_json writes it.
    m.has_pose = f.has("rotation") || f.has("translation");
    if (m.has_pose) {
      const json& r = f["rotation"];
      if (!r.is_array() || r.size() != 3) wrong(f.at("rotation"), "3 rows of 3 numbers", r);
      for (int row = 0; row < 3; ++row) {
        auto v = numbers<3>(r[row], f.at("rotation") + "/" + std::to_string(row));
        for (int c = 0; c < 3; ++c) m.rotation(row, c) = v[c];
      }
      auto [x, y, z] = numbers<3>(f["translation"], f.at("translation"));
      m.translation = {x, y, z};
      if (f.has("reprojection_error")) m.reprojection_error = number(f["reprojection_error"], f.at("reprojection_error"));
    }
    return m;
  });
}

Events events_from_json(const json& j) {
  return list_of<Event>(j, [](const json& item, const std::string& where) {
    Fields f(item, where, {"kind", "object", "sphere", "distance"});
    Event e;
    e.kind = text(f["kind"], f.at("kind"));
    if (e.kind != "enter" && e.kind != "stay" && e.kind != "exit")
      wrong(f.at("kind"), "\"enter\", \"stay\" or \"exit\"", f["kind"]);
    e.object = text(f["object"], f.at("object"));
    e.sphere = integer(f["sphere"], f.at("sphere"));
    e.distance = number(f["distance"], f.at("distance"));
    return e;
  });
}

std::optional<Packet> packet_from_json(const PortType& type, const json& j, std::int64_t seq, Nanos capture) {
  try {
    if (type.cpp_type == typeid(Blobs2d)) return Packet::make(blobs2d_from_json(j), seq, capture);
    if (type.cpp_type == typeid(Spheres3d)) return Packet::make(spheres3d_from_json(j), seq, capture);
    if (type.cpp_type == typeid(Markers)) return Packet::make(markers_from_json(j), seq, capture);
    if (type.cpp_type == typeid(Events)) return Packet::make(events_from_json(j), seq, capture);
  } catch (const Error& e) {
    throw Error("'" + type.name + "' at " + e.what());
  }
  return std::nullopt;
}

void register_vision_types(PortTypeRegistry& types) {
  auto mat = [](const cv::Mat& m) { return to_json(m); };
  types.add<cv::Mat>("image", "an 8-bit image, grey or BGR: for nodes that take either", mat);
  types.add<cv::Mat>("image.gray8", "8-bit single-channel image (CV_8UC1)", mat, "image");
  types.add<cv::Mat>("image.bgr8", "8-bit BGR image (CV_8UC3)", mat, "image");
  types.add<cv::Mat>("mask", "8-bit mask, 0 or 255 (CV_8UC1)", mat, "image.gray8");
  types.add<cv::Mat>("disparity", "disparity in float pixels, invalid = NaN (CV_32FC1)", mat);
  types.add<cv::Mat>("depth", "depth along z in metres, invalid = NaN (CV_32FC1)", mat);
  types.add<cv::Mat>("points3d", "3D points in metres, camera frame (CV_32FC3)", mat);
  types.add<Rig>("rig", "stereo calibration: K, D, R, T, rectification, Q, maps",
                 [](const Rig& r) { return to_json(r); });
  types.add<Blobs2d>("blobs2d", "2D bodies: bbox, ellipse, centre, area",
                     [](const Blobs2d& b) { return to_json(b); });
  types.add<Spheres3d>("spheres3d", "3D bounding spheres, metres, camera frame",
                       [](const Spheres3d& s) { return to_json(s); });
  types.add<Markers>("markers", "fiducial markers: id, family, corners, pose",
                     [](const Markers& m) { return to_json(m); });
  types.add<Events>("events", "collisions between spheres and virtual objects",
                    [](const Events& e) { return to_json(e); });
  types.add<SceneState>("scene_state", "the scene's objects this frame: pose, shown, touched, colour",
                        [](const SceneState& s) { return to_json(s); });
}

}  // namespace mxr
