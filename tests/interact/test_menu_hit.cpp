// interact.menu_depth and interact.menu_hit (thesis 5.4): a sphere's screen box against
// the projection of points on its surface, the menu depth threshold from the spheres'
// depths, enter / stay / exit as a box passes over the menu, and the errors at open.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "nodes/interact/menu_hit.hpp"
#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"

using mxr::json;

namespace {

const mxr::Registry& registry() {
  static const mxr::Registry r = [] {
    mxr::Registry reg;
    mxr::register_vision_types(reg.port_types());
    mxr::register_interact_nodes(reg);
    return reg;
  }();
  return r;
}

mxr::CameraModel camera() { return mxr::pinhole_camera(500, 500, 319.5, 239.5, {640, 480}); }

// A rectified rig of focal length f (px) and baseline b (m), as stereoRectify gives it.
mxr::Rig rig(double f, double b) {
  mxr::Rig r;
  r.image_size = {640, 480};
  r.P1 = (cv::Mat_<double>(3, 4) << f, 0, 319.5, 0, 0, f, 239.5, 0, 0, 0, 1, 0);
  r.P2 = r.P1.clone();
  r.P2.at<double>(0, 3) = -f * b;
  return r;
}

mxr::Blob2d blob(int x, int y, int w, int h) {
  mxr::Blob2d b;
  b.bbox = {x, y, w, h};
  b.area = w * h;
  return b;
}

// Three spheres in a row at 0.6 m (screen boxes about 50 px wide, centres 150 px apart)
// and a cube that is no menu item.
const char* kMenu = R"([
  {"name": "a", "shape": "sphere", "offset": [-0.18, 0, 0.6], "radius": 0.03,
   "while_touched": [{"target": "a", "colour": [1, 0, 0]}]},
  {"name": "b", "shape": "sphere", "offset": [0, 0, 0.6], "radius": 0.03},
  {"name": "c", "shape": "sphere", "offset": [0.18, 0, 0.6], "radius": 0.03},
  {"name": "road", "shape": "cube", "offset": [0, 0.1, 1.5], "half": 0.2}])";

std::string kinds(const mxr::Events& e) {
  std::string s;
  for (const auto& ev : e) s += ev.object + ":" + ev.kind + " ";
  return s;
}

std::string open_error(const char* type, const json& params, const std::vector<std::string>& connected = {"rig"}) {
  try {
    mxr::NodeRunner r(registry(), type, params, connected);
  } catch (const mxr::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("sphere_screen_box: the box every surface point projects into, touched by the outline") {
  const mxr::CameraModel cam = camera();
  SUBCASE("on the axis: half width f tan(asin(r / z))") {
    const cv::Rect2d box = mxr::sphere_screen_box({0, 0, 1}, 0.1, cam);
    const double half = 500 * 0.1 / std::sqrt(1 - 0.01);
    CHECK(box.x == doctest::Approx(319.5 - half));
    CHECK(box.width == doctest::Approx(2 * half));
    CHECK(box.y == doctest::Approx(239.5 - half));
    CHECK(box.height == doctest::Approx(2 * half));
  }
  for (const cv::Point3d c : {cv::Point3d(0.3, -0.2, 0.8), cv::Point3d(-0.5, 0.4, 0.9), cv::Point3d(0.05, 0.3, 0.4)}) {
    CAPTURE(c);
    const double r = 0.07;
    const cv::Rect2d box = mxr::sphere_screen_box(c, r, cam);
    // Off the axis the outline is an ellipse, so the box is not centre +- f r / z.
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    constexpr int kSteps = 400;
    for (int i = 0; i <= kSteps; ++i)
      for (int j = 0; j < 2 * kSteps; ++j) {
        const double th = CV_PI * i / kSteps, ph = CV_PI * j / kSteps;
        const cv::Point3d p = c + r * cv::Point3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        const double u = 500 * p.x / p.z + 319.5, v = 500 * p.y / p.z + 239.5;
        x0 = std::min(x0, u), x1 = std::max(x1, u), y0 = std::min(y0, v), y1 = std::max(y1, v);
      }
    // Every point inside; the sampled extremes within 0.05 px of the edges.
    CHECK(x0 >= box.x - 1e-9);
    CHECK(x1 <= box.x + box.width + 1e-9);
    CHECK(y0 >= box.y - 1e-9);
    CHECK(y1 <= box.y + box.height + 1e-9);
    CHECK(x0 - box.x < 0.05);
    CHECK(box.x + box.width - x1 < 0.05);
    CHECK(y0 - box.y < 0.05);
    CHECK(box.y + box.height - y1 < 0.05);
  }
  CHECK_THROWS_WITH_AS(mxr::sphere_screen_box({0, 0, 0.05}, 0.1, cam), doctest::Contains("reaches behind the camera"),
                       mxr::Error);
}

TEST_CASE("the menu depth threshold: from the nearest sphere's front to the farthest one's back, plus the margin") {
  const mxr::Scene scene = mxr::load_scene(json::parse(R"([
    {"name": "near", "shape": "sphere", "offset": [0.1, 0, 0.6], "radius": 0.03},
    {"name": "far", "shape": "sphere", "offset": [-0.1, 0, 0.7], "radius": 0.05},
    {"name": "off", "shape": "sphere", "offset": [0, 0, 2], "radius": 0.05, "collide": false},
    {"name": "wall", "shape": "box", "offset": [0, 0, 3], "half": [1, 1, 0.1]}])"));
  const mxr::DepthRange range = mxr::menu_depth_range(scene, 0.02);
  CHECK(range.near == doctest::Approx(0.55));
  CHECK(range.far == doctest::Approx(0.77));
  CHECK(mxr::menu_spheres(scene) == std::vector<int>{0, 1});

  // The node: disparities f B / Z for Z just inside and just outside the threshold.
  mxr::NodeRunner r(registry(), "interact.menu_depth", {{"scene", json::parse(kMenu)}, {"margin", 0.02}}, {"rig"});
  const double fb = 500 * 0.06;  // threshold 0.55 .. 0.65 m
  cv::Mat disparity(1, 6, CV_32F);
  const float zs[] = {0.549f, 0.551f, 0.6f, 0.649f, 0.651f, 2.0f};
  for (int i = 0; i < 6; ++i) disparity.at<float>(i) = static_cast<float>(fb / zs[i]);
  cv::Mat with_nan = disparity.clone();
  with_nan.at<float>(2) = std::numeric_limits<float>::quiet_NaN();
  r.push<mxr::Rig>("rig", rig(500, 0.06), 0);
  r.push("disparity", disparity, 0);
  r.push("disparity", with_nan, 1);
  r.run();
  REQUIRE(r.outputs("mask").size() == 2);
  const cv::Mat expected = (cv::Mat_<std::uint8_t>(1, 6) << 0, 255, 255, 255, 0, 0);
  CHECK(cv::norm(r.output<cv::Mat>("mask", 0), expected, cv::NORM_INF) == 0);
  CHECK(r.output<cv::Mat>("mask", 1).at<std::uint8_t>(2) == 0);  // invalid is never within
}

TEST_CASE("menu_hits: enter, stay, exit as a box sweeps across the menu, the reactions with them") {
  mxr::SceneState state = mxr::initial_state(std::make_shared<const mxr::Scene>(mxr::load_scene(json::parse(kMenu))));
  const std::vector<int> menu = mxr::menu_spheres(*state.scene);
  REQUIRE(menu == std::vector<int>{0, 1, 2});
  const mxr::CameraModel cam = camera();
  const cv::Rect2d a = mxr::sphere_screen_box({-0.18, 0, 0.6}, 0.03, cam);
  const cv::Rect2d b = mxr::sphere_screen_box({0, 0, 0.6}, 0.03, cam);
  // A 40 x 40 box at the menu's height; pixel x covers x - 0.5 .. x + 0.5, so a box whose
  // last pixel is the one left of a's edge does not overlap it.
  const int y = 220, left_of_a = static_cast<int>(std::ceil(a.x - 0.5)) - 40;
  const std::vector<std::pair<mxr::Blobs2d, std::string>> frames = {
      {{}, ""},
      {{blob(left_of_a, y, 40, 40)}, ""},
      {{blob(left_of_a + 1, y, 40, 40)}, "a:enter "},
      {{blob(static_cast<int>(a.x) + 5, y, 40, 40)}, "a:stay "},
      // Between a and b: a box over neither.
      {{blob(static_cast<int>(a.br().x) + 2, y, static_cast<int>(b.x - a.br().x) - 4, 40)}, "a:exit "},
      // Two blobs: b by the second one, over a gap; then none at all.
      {{blob(0, 0, 10, 10), blob(static_cast<int>(b.x) + 10, y, 30, 30)}, "b:enter "},
      {{}, "b:exit "},
      // Above the menu's row: no overlap with any box.
      {{blob(250, static_cast<int>(a.y) - 60, 140, 50)}, ""}};
  for (std::size_t i = 0; i < frames.size(); ++i) {
    CAPTURE(i);
    mxr::Events events;
    mxr::menu_hits(frames[i].first, cam, menu, 1.0 / 30, state, events);
    CHECK(kinds(events) == frames[i].second);
    for (const mxr::Event& e : events) {
      CHECK(std::isnan(e.distance));
      if (e.kind != "exit") CHECK(e.sphere == static_cast<int>(frames[i].first.size()) - 1);
    }
    CHECK(state.objects[0].touched == (frames[i].second == "a:enter " || frames[i].second == "a:stay "));
    if (i == 3) CHECK(state.objects[0].colour == cv::Vec3f(1, 0, 0));  // touched: recoloured
  }
  CHECK(state.objects[0].colour == cv::Vec3f(0.8f, 0.8f, 0.8f));  // let go: as declared
}

TEST_CASE("interact.menu_hit node: the rig's left camera projects the menu, events per frame") {
  mxr::NodeRunner r(registry(), "interact.menu_hit", {{"scene", json::parse(kMenu)}}, {"rig"});
  // A 1000 px camera: b's screen box is about 100 px wide, so a box 40 px right of the
  // image centre overlaps it; with the 500 px camera below it would not.
  r.push<mxr::Rig>("rig", rig(1000, 0.06), 0);
  r.push<mxr::Blobs2d>("blobs", {blob(360, 230, 20, 20)}, 0);
  r.push<mxr::Blobs2d>("blobs", {blob(360, 230, 20, 20)}, 1);
  r.push<mxr::Rig>("rig", rig(500, 0.06), 2);
  r.push<mxr::Blobs2d>("blobs", {blob(360, 230, 20, 20)}, 2);
  r.run();
  REQUIRE(r.outputs("events").size() == 3);
  CHECK(kinds(r.output<mxr::Events>("events", 0)) == "b:enter ");
  CHECK(kinds(r.output<mxr::Events>("events", 1)) == "b:stay ");
  CHECK(kinds(r.output<mxr::Events>("events", 2)) == "b:exit ");
  CHECK(r.output<mxr::SceneState>("state", 1).objects[1].touched);
  CHECK_FALSE(r.output<mxr::SceneState>("state", 2).objects[1].touched);
}

TEST_CASE("interact.menu_hit and menu_depth: a scene without a menu, or no rig, is an error at open") {
  for (const char* type : {"interact.menu_hit", "interact.menu_depth"}) {
    CAPTURE(type);
    CHECK(open_error(type, {{"scene", json::parse(kMenu)}}).empty());
    CHECK(open_error(type, {{"scene", json::parse(R"([{"name": "road", "shape": "cube", "half": 0.2},
        {"name": "ghost", "shape": "sphere", "offset": [0, 0, 1], "radius": 0.1, "collide": false}])")}})
              .find("the scene has no menu spheres") != std::string::npos);
    CHECK(open_error(type, {{"scene", json::parse(R"([{"name": "m", "shape": "sphere", "marker": 3, "radius": 0.1}])")}})
              .find("objects[0] ('m'): a menu sphere floats in the camera frame, so it takes no 'marker' (got 3)") !=
          std::string::npos);
    CHECK(open_error(type, {{"scene", json::parse(R"([{"name": "m", "shape": "sphere", "offset": [0, 0, 0.05], "radius": 0.1}])")}})
              .find("objects[0] ('m'): a menu sphere must lie in front of the camera") != std::string::npos);
    CHECK(open_error(type, {{"scene", "no/such/scene.json"}}).find("scene file 'no/such/scene.json' cannot be opened") !=
          std::string::npos);
  }
  CHECK(open_error("interact.menu_hit", {{"scene", json::parse(kMenu)}}, {}).find("no intrinsics: connect a rig") !=
        std::string::npos);
  CHECK(open_error("interact.menu_hit", {{"scene", json::parse(kMenu)}, {"fx", 500.0}, {"cx", 319.5}, {"cy", 239.5}}, {})
            .empty());
  CHECK(open_error("interact.menu_depth", {{"scene", json::parse(kMenu)}}, {}).find("no rig: connect the 'rig' input") !=
        std::string::npos);
}
