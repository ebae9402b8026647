// interact.collision: hand spheres against marker-borne bounding spheres, enter / stay /
// exit over a sequence of frames.
#include <doctest/doctest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "nodes/interact/collision.hpp"
#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"

using mxr::json;

namespace {

mxr::Marker marker_at(int id, cv::Vec3d rvec, cv::Vec3d t) {
  mxr::Marker m;
  m.id = id;
  m.has_pose = true;
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  m.rotation = cv::Matx33d(R);
  m.translation = t;
  return m;
}

mxr::Sphere3d sphere(double x, double y, double z, double r) {
  mxr::Sphere3d s;
  s.centre = {x, y, z};
  s.radius = r;
  return s;
}

const mxr::Registry& registry() {
  static const mxr::Registry r = [] {
    mxr::Registry reg;
    mxr::register_vision_types(reg.port_types());
    mxr::register_interact_nodes(reg);
    return reg;
  }();
  return r;
}

}  // namespace

TEST_CASE("object_centre carries the offset by the marker's pose (marker frame, z into it)") {
  const mxr::CollisionObject arrow{"arrow", 3, {0.05, 0, -0.02}, 0.01};
  // A marker turned 90 degrees about the camera's z axis: its x runs along camera y.
  const mxr::Markers markers = {marker_at(1, {0, 0, 0}, {9, 9, 9}),
                                marker_at(3, {0, 0, CV_PI / 2}, {0.1, 0.2, 0.5})};
  const auto c = mxr::object_centre(arrow, markers);
  REQUIRE(c.has_value());
  CHECK((*c)[0] == doctest::Approx(0.1));
  CHECK((*c)[1] == doctest::Approx(0.25));
  CHECK((*c)[2] == doctest::Approx(0.48));  // in front of the marker: nearer the camera
  CHECK_FALSE(mxr::object_centre(arrow, {marker_at(4, {0, 0, 0}, {0, 0, 1})}).has_value());
  const mxr::CollisionObject fixed{"button", -1, {0.0, 0.1, 0.6}, 0.02};
  CHECK((*mxr::object_centre(fixed, {}))[1] == doctest::Approx(0.1));
}

TEST_CASE("nearest_sphere picks the closest hand sphere and gives the gap between surfaces") {
  const mxr::CollisionObject ball{"ball", -1, {0, 0, 1}, 0.1};
  const mxr::Spheres3d spheres = {sphere(0.5, 0, 1, 0.1), sphere(0, 0.25, 1, 0.05), sphere(0, 0, 3, 0.2)};
  const mxr::Contact c = mxr::nearest_sphere(ball, spheres, {});
  CHECK(c.sphere == 1);
  CHECK(c.distance == doctest::Approx(0.1));  // 0.25 - 0.1 - 0.05
  const mxr::Contact none = mxr::nearest_sphere(ball, {}, {});
  CHECK(none.sphere == -1);
  CHECK(std::isnan(none.distance));
}

TEST_CASE("collision_events: enter, stay, exit as a hand passes through an object") {
  const std::vector<mxr::CollisionObject> objects = {{"left", 3, {-0.05, 0, -0.02}, 0.02},
                                                     {"right", 3, {0.05, 0, -0.02}, 0.02}};
  const mxr::Markers markers = {marker_at(3, {0, 0, 0}, {0, 0, 0.5})};
  // The hand (r = 3.2 cm) sweeps from far left to far right at the objects' depth.
  const double xs[] = {-0.2, -0.09, -0.05, 0.0, 0.05, 0.2};
  std::vector<bool> touching;
  std::vector<mxr::Events> frames;
  for (double x : xs) {
    mxr::Events events;
    mxr::collision_events(objects, {sphere(x, 0, 0.48, 0.032)}, markers, 0.0, touching, events);
    frames.push_back(events);
  }
  const auto kinds = [](const mxr::Events& e) {
    std::string s;
    for (const auto& ev : e) s += ev.object + ":" + ev.kind + " ";
    return s;
  };
  CHECK(kinds(frames[0]) == "");
  CHECK(kinds(frames[1]) == "left:enter ");  // gap 0.04 - 0.052
  CHECK(kinds(frames[2]) == "left:stay ");
  CHECK(kinds(frames[3]) == "left:stay right:enter ");  // both gaps -0.002
  CHECK(kinds(frames[4]) == "left:exit right:stay ");
  CHECK(kinds(frames[5]) == "right:exit ");
  CHECK(frames[1][0].sphere == 0);
  CHECK(frames[1][0].distance == doctest::Approx(-0.012));
  CHECK(frames[5][0].distance == doctest::Approx(0.15 - 0.052));
}

TEST_CASE("collision_events: an object whose marker is lost exits, and a margin widens touch") {
  const std::vector<mxr::CollisionObject> objects = {{"menu", 5, {0, 0, 0}, 0.02}};
  std::vector<bool> touching;
  mxr::Events a, b, c;
  const mxr::Spheres3d hand = {sphere(0, 0, 0.55, 0.02)};  // gap 0.01 from the marker centre
  mxr::collision_events(objects, hand, {marker_at(5, {0, 0, 0}, {0, 0, 0.5})}, 0.0, touching, a);
  CHECK(a.empty());
  mxr::collision_events(objects, hand, {marker_at(5, {0, 0, 0}, {0, 0, 0.5})}, 0.015, touching, b);
  REQUIRE(b.size() == 1);
  CHECK(b[0].kind == "enter");
  mxr::collision_events(objects, hand, {}, 0.015, touching, c);  // marker not seen
  REQUIRE(c.size() == 1);
  CHECK(c[0].kind == "exit");
  CHECK(c[0].sphere == -1);
  CHECK(std::isnan(c[0].distance));
}

TEST_CASE("interact.collision node: events per frame, state kept across frames") {
  const json params = {{"objects", json::parse(R"([{"name": "arrow", "marker": 2,
                                                   "offset": [0, 0, -0.01], "radius": 0.02}])")}};
  mxr::NodeRunner r(registry(), "interact.collision", params);
  const mxr::Markers markers = {marker_at(2, {0.1, 0.2, 0.3}, {0.0, 0.0, 0.4})};
  const double zs[] = {0.2, 0.38, 0.39, 0.2};
  for (int i = 0; i < 4; ++i) {
    r.push<mxr::Spheres3d>("spheres", {sphere(0, 0, zs[i], 0.02)}, i + 1);
    r.push<mxr::Markers>("markers", markers, i + 1);
  }
  r.run();
  REQUIRE(r.outputs("events").size() == 4);
  CHECK(r.output<mxr::Events>("events", 0).empty());
  REQUIRE(r.output<mxr::Events>("events", 1).size() == 1);
  CHECK(r.output<mxr::Events>("events", 1)[0].kind == "enter");
  CHECK(r.output<mxr::Events>("events", 2)[0].kind == "stay");
  CHECK(r.output<mxr::Events>("events", 3)[0].kind == "exit");
  CHECK(r.output<mxr::Events>("events", 3)[0].object == "arrow");
}

TEST_CASE("interact.collision: a bad object list is an error at load") {
  const auto load = [](const char* objects) {
    std::string message;
    try {
      mxr::NodeRunner r(registry(), "interact.collision", {{"objects", json::parse(objects)}});
    } catch (const mxr::Error& e) {
      message = e.what();
    }
    return message;
  };
  CHECK(load(R"([{"name": "a", "offset": [0, 0, 0]}])").find("objects[0].radius: required") != std::string::npos);
  CHECK(load(R"([{"name": "a", "radius": 0.1, "colour": [1, 0, 0]}])").find("unknown field \"colour\"") != std::string::npos);
  CHECK(load(R"([{"name": "a", "radius": 0.1}, {"name": "a", "radius": 0.2}])").find("used twice") != std::string::npos);
  CHECK(load(R"([{"name": "a", "radius": 0.1, "offset": [0, 0]}])").find("objects[0].offset") != std::string::npos);
  CHECK(load(R"([{"name": "a", "radius": 0.1, "marker": 1}])").empty());
}
