// interact.collision: hand spheres against the scene's own shapes (spheres, oriented
// boxes on markers), enter / stay / exit over a sequence of frames, and the reactions a
// touch sets off.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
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

mxr::SceneState state_of(const char* objects) {
  return mxr::initial_state(std::make_shared<const mxr::Scene>(mxr::load_scene(json::parse(objects))));
}

std::string kinds(const mxr::Events& e) {
  std::string s;
  for (const auto& ev : e) s += ev.object + ":" + ev.kind + " ";
  return s;
}

}  // namespace

TEST_CASE("a sphere against spheres: the gap between the surfaces, nearest hand first") {
  mxr::SceneState state = state_of(R"([{"name": "ball", "shape": "sphere", "offset": [0, 0, 1], "radius": 0.1}])");
  mxr::place_objects({}, state);
  const mxr::Spheres3d spheres = {sphere(0.5, 0, 1, 0.1), sphere(0, 0.25, 1, 0.05), sphere(0, 0, 3, 0.2)};
  const mxr::Contact c = mxr::nearest_sphere(state.scene->objects[0], state.objects[0], spheres);
  CHECK(c.sphere == 1);
  CHECK(c.distance == doctest::Approx(0.1));  // 0.25 - 0.1 - 0.05
  const mxr::Contact none = mxr::nearest_sphere(state.scene->objects[0], state.objects[0], {});
  CHECK(none.sphere == -1);
  CHECK(std::isnan(none.distance));
}

TEST_CASE("an oriented box on a marker: gaps to its faces, edges and inside, in the marker's axes") {
  // A flat box 10 x 4 x 1 cm on marker 3, which is turned 90 degrees about the camera's z:
  // the box's long x axis runs along the camera's y.
  mxr::SceneState state = state_of(R"([{"name": "bar", "shape": "box", "marker": 3,
                                        "offset": [0.05, 0, -0.02], "half": [0.05, 0.02, 0.005]}])");
  mxr::place_objects({marker_at(3, {0, 0, CV_PI / 2}, {0.1, 0.2, 0.5})}, state);
  const mxr::SceneObject& bar = state.scene->objects[0];
  const mxr::ObjectState& s = state.objects[0];
  REQUIRE(s.seen);
  CHECK(s.position[0] == doctest::Approx(0.1));
  CHECK(s.position[1] == doctest::Approx(0.25));
  CHECK(s.position[2] == doctest::Approx(0.48));  // in front of the marker: nearer the camera
  const cv::Point3d c(0.1, 0.25, 0.48);
  // Along the camera's y (the box's x): the face is 5 cm out; along camera x only 2 cm.
  CHECK(mxr::sphere_gap(bar, s, c + cv::Point3d(0, 0.08, 0), 0.01) == doctest::Approx(0.02));
  CHECK(mxr::sphere_gap(bar, s, c + cv::Point3d(0.08, 0, 0), 0.01) == doctest::Approx(0.05));
  // Off a corner edge: the distance to the edge, not to either face.
  CHECK(mxr::sphere_gap(bar, s, c + cv::Point3d(0.05, 0.08, 0), 0.0) == doctest::Approx(std::hypot(0.03, 0.03)));
  // Inside: negative, as deep as the sphere reaches (nearest face 5 mm away, radius 1 cm).
  CHECK(mxr::sphere_gap(bar, s, c, 0.01) == doctest::Approx(-0.015));
  // A sphere that would touch the box's bounding sphere but not the box itself.
  CHECK(mxr::sphere_gap(bar, s, c + cv::Point3d(0.03, 0.045, 0), 0.005) > 0);
}

TEST_CASE("collision_events: enter, stay, exit as a hand passes through two boxes") {
  mxr::SceneState state = state_of(R"([
    {"name": "left", "shape": "cube", "marker": 3, "offset": [-0.05, 0, -0.02], "half": 0.02},
    {"name": "right", "shape": "cube", "marker": 3, "offset": [0.05, 0, -0.02], "half": 0.02}])");
  const mxr::Markers markers = {marker_at(3, {0, 0, 0}, {0, 0, 0.5})};
  // The hand (r = 3.2 cm) sweeps from far left to far right at the boxes' depth.
  const double xs[] = {-0.2, -0.09, -0.05, 0.0, 0.05, 0.2};
  std::vector<mxr::Events> frames;
  for (double x : xs) {
    mxr::Events events;
    mxr::collision_events({sphere(x, 0, 0.48, 0.032)}, markers, 0.0, 1.0 / 30, state, events);
    frames.push_back(events);
  }
  CHECK(kinds(frames[0]) == "");
  CHECK(kinds(frames[1]) == "left:enter ");  // the face at x = -0.07: gap 0.02 - 0.032
  CHECK(kinds(frames[2]) == "left:stay ");
  CHECK(kinds(frames[3]) == "left:stay right:enter ");  // both faces 3 cm away: gap -0.002
  CHECK(kinds(frames[4]) == "left:exit right:stay ");
  CHECK(kinds(frames[5]) == "right:exit ");
  CHECK(frames[1][0].sphere == 0);
  CHECK(frames[1][0].distance == doctest::Approx(-0.012));
  CHECK(frames[5][0].distance == doctest::Approx(0.2 - 0.07 - 0.032));
}

TEST_CASE("collision_events: an object whose marker is lost exits, and a margin widens touch") {
  mxr::SceneState state = state_of(R"([{"name": "menu", "shape": "sphere", "marker": 5, "radius": 0.02}])");
  mxr::Events a, b, c;
  const mxr::Spheres3d hand = {sphere(0, 0, 0.55, 0.02)};  // gap 0.01 from the marker centre
  mxr::collision_events(hand, {marker_at(5, {0, 0, 0}, {0, 0, 0.5})}, 0.0, 0.0, state, a);
  CHECK(a.empty());
  mxr::collision_events(hand, {marker_at(5, {0, 0, 0}, {0, 0, 0.5})}, 0.015, 0.0, state, b);
  REQUIRE(b.size() == 1);
  CHECK(b[0].kind == "enter");
  mxr::collision_events(hand, {}, 0.015, 0.0, state, c);  // marker not seen
  REQUIRE(c.size() == 1);
  CHECK(c[0].kind == "exit");
  CHECK(c[0].sphere == -1);
  CHECK(std::isnan(c[0].distance));
  CHECK_FALSE(state.objects[0].seen);
}

TEST_CASE("reactions: a touched arrow turns the model at its rate, recolours and shows, and stops when let go") {
  mxr::SceneState state = state_of(R"([
    {"name": "model", "shape": "box", "marker": 0, "offset": [0, 0, -0.03], "half": [0.04, 0.02, 0.03]},
    {"name": "sign", "shape": "plane", "marker": 0, "half": [0.02, 0.01], "visible": false},
    {"name": "arrow", "shape": "arrow", "marker": 0, "offset": [0.1, 0, -0.01], "half": [0.03, 0.015, 0.005],
     "colour": [0, 0, 1], "highlight": [1, 1, 0],
     "while_touched": [{"target": "model", "turn": {"axis": [0, 0, 2], "rate": 90}},
                       {"target": "model", "colour": [1, 0, 0]},
                       {"target": "sign", "show": true}]}])");
  const mxr::Markers markers = {marker_at(0, {0, 0, 0}, {0, 0, 0.6})};
  const mxr::Spheres3d on = {sphere(0.1, 0, 0.59, 0.02)}, off = {sphere(0.5, 0, 0.59, 0.02)};
  mxr::Events events;
  // 30 frames touched at 30 Hz: a quarter turn about the marker's z.
  for (int i = 0; i < 30; ++i) mxr::collision_events(on, markers, 0.0, 1.0 / 30, state, events);
  const mxr::ObjectState& model = state.objects[0];
  CHECK(model.rotation(0, 0) == doctest::Approx(0).epsilon(1e-9));
  CHECK(model.rotation(1, 0) == doctest::Approx(1));  // x turned onto y (z into the marker)
  CHECK(model.colour == cv::Vec3f(1, 0, 0));
  CHECK(state.objects[1].visible);
  CHECK(state.objects[2].colour == cv::Vec3f(1, 1, 0));  // the arrow itself, highlighted
  // Let go: the turn stays, colour and visibility come back.
  mxr::collision_events(off, markers, 0.0, 1.0 / 30, state, events);
  CHECK(model.rotation(1, 0) == doctest::Approx(1));
  CHECK(model.colour == cv::Vec3f(0.8f, 0.8f, 0.8f));
  CHECK_FALSE(state.objects[1].visible);
  CHECK(state.objects[2].colour == cv::Vec3f(0, 0, 1));
}

TEST_CASE("interact.collision node: events per frame, the state across frames, turns by seq") {
  const json params = {{"scene", json::parse(R"([
      {"name": "arrow", "shape": "sphere", "marker": 2, "offset": [0, 0, -0.01], "radius": 0.02,
       "while_touched": [{"target": "wheel", "turn": {"axis": [0, 0, 1], "rate": 30}}]},
      {"name": "wheel", "shape": "cube", "marker": 2, "half": 0.01, "collide": false}])")},
                       {"frame_rate", 10.0}};
  mxr::NodeRunner r(registry(), "interact.collision", params);
  const mxr::Markers markers = {marker_at(2, {0, 0, 0}, {0.0, 0.0, 0.4})};
  const double zs[] = {0.2, 0.38, 0.39, 0.2};
  const int seqs[] = {1, 2, 4, 5};  // frame 3 was dropped upstream: it still counts
  for (int i = 0; i < 4; ++i) {
    r.push<mxr::Spheres3d>("spheres", {sphere(0, 0, zs[i], 0.02)}, seqs[i]);
    r.push<mxr::Markers>("markers", markers, seqs[i]);
  }
  r.run();
  REQUIRE(r.outputs("events").size() == 4);
  CHECK(r.output<mxr::Events>("events", 0).empty());
  CHECK(kinds(r.output<mxr::Events>("events", 1)) == "arrow:enter ");
  CHECK(kinds(r.output<mxr::Events>("events", 2)) == "arrow:stay ");
  CHECK(kinds(r.output<mxr::Events>("events", 3)) == "arrow:exit ");
  // Touched at seq 2 (0.1 s) and 4 (0.2 s more): 30 deg/s x 0.3 s = 9 degrees.
  const mxr::SceneState& last = r.output<mxr::SceneState>("state", 3);
  CHECK(std::atan2(last.objects[1].rotation(1, 0), last.objects[1].rotation(0, 0)) * 180 / CV_PI ==
        doctest::Approx(9));
}

TEST_CASE("interact.collision: a bad scene is an error at load that names the object and field") {
  const auto load = [](const json& scene) {
    std::string message;
    try {
      mxr::NodeRunner r(registry(), "interact.collision", {{"scene", scene}});
    } catch (const mxr::Error& e) {
      message = e.what();
    }
    return message;
  };
  CHECK(load(json::parse(R"([{"name": "a", "shape": "sphere"}])")).find("objects[0].radius: required") != std::string::npos);
  CHECK(load(json::parse(R"([{"name": "a", "shape": "box", "half": [0.1, 0.1]}])")).find("objects[0].half") != std::string::npos);
  CHECK(load(json::parse(R"([{"name": "a", "shape": "cube", "half": 0.1, "while_touched": [{"target": "b", "show": true}]}])"))
            .find("objects[0].while_touched[0].target: no object named \"b\"") != std::string::npos);
  CHECK(load("no/such/scene.json").find("scene file 'no/such/scene.json' cannot be opened") != std::string::npos);
  CHECK(load(json::parse(R"([{"name": "a", "shape": "cube", "half": 0.1}])")).empty());
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry(), "interact.collision"),
                       doctest::Contains("missing required param 'scene'"), mxr::Error);
}

TEST_CASE("a scene file: read with its folder's meshes, errors at file:line:col") {
  const auto dir = std::filesystem::temp_directory_path() / "mxr_scene_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "m.obj") << "v 0 0 0\nv 1 0 0\nv 0 2 0\nf 1 2 3\n";
  std::ofstream(dir / "good.json") << R"({"format": "mxr.scene", "version": 1, "objects": [
    {"name": "m", "shape": "mesh", "mesh": "m.obj", "half": [0.05, 0.05, 0.05]}]})";
  const mxr::Scene scene = mxr::load_scene((dir / "good.json").string());
  REQUIRE(scene.objects.size() == 1);
  CHECK(scene.objects[0].mesh == (dir / "m.obj").string());  // next to the scene file
  std::ofstream(dir / "bad.json") << "{\"format\": \"mxr.scene\", \"version\": 1, \"objects\": [\n"
                                     "  {\"name\": \"b\", \"shape\": \"box\",\n"
                                     "   \"half\": [0.1, -1, 0.1]}]}";
  const std::string bad = (dir / "bad.json").string();
  CHECK(mxr::check_scene_param(bad) == bad + ":3:12: objects[0].half: must be [hx, hy, hz] > 0 m (got [0.1,-1,0.1])");
  std::ofstream(dir / "v2.json") << R"({"format": "mxr.scene", "version": 2, "objects": []})";
  CHECK(mxr::check_scene_param((dir / "v2.json").string()).find("scene.version: expected version 1") != std::string::npos);
  std::filesystem::remove_all(dir);
}
