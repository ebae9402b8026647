// The end-to-end checks of issue 12 section 6 on graphs/hand_ar.json as shipped, against
// source.synthetic_ar's truth: its vision nodes run unchanged (the render and the video
// are left out), and sinks added on the source's truth outputs sit beside the graph's own
// logs. The fourth check renders hand_ar's scene at the true and at the found marker pose.
// Last, bench_hand_ar's reference, the same work as a sequential loop, is checked to
// compute what the graph computes.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/io/hand_ar_loop.hpp"
#include "nodes/io/synthetic_ar.hpp"
#include "nodes/register_all.hpp"
#include "nodes/scene.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"

namespace fs = std::filesystem;
using mxr::json;

namespace {

// seq -> value of one JSON-lines log.
std::map<std::int64_t, json> read_log(const fs::path& path) {
  std::map<std::int64_t, json> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line);
    out[j.at("seq").get<std::int64_t>()] = j.at("value");
  }
  return out;
}

cv::Point3d point(const json& v) { return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()}; }

// hand_ar's vision part, writing its logs and the truth into `dir`.
mxr::Graph hand_ar_vision(const fs::path& dir) {
  std::ifstream in("graphs/hand_ar.json");
  json g = json::parse(in);
  const std::set<std::string> dropped = {"render", "video"};
  json nodes = json::array(), edges = json::array();
  for (json n : g["nodes"]) {
    if (dropped.count(n["id"])) continue;
    if (n["type"] == "sink.jsonl") n["params"]["path"] = (dir / (n["id"].get<std::string>() + ".jsonl")).string();
    nodes.push_back(n);
  }
  auto dropped_end = [&](const json& e, const char* key) {
    const std::string end = e[key];
    return dropped.count(end.substr(0, end.find('.'))) > 0;
  };
  for (const json& e : g["edges"])
    if (!dropped_end(e, "from") && !dropped_end(e, "to")) edges.push_back(e);
  for (const auto& [id, from] : {std::pair<std::string, std::string>{"true_hand", "cam.hand"},
                                 {"true_marker", "cam.marker"}, {"found_markers", "tag.markers"}}) {
    nodes.push_back({{"id", id}, {"type", "sink.jsonl"}, {"partition", "vision"},
                     {"params", {{"path", (dir / (id + ".jsonl")).string()}}}});
    edges.push_back({{"from", from}, {"to", id + ".in"}});
  }
  g["nodes"] = nodes;
  g["edges"] = edges;
  g["partitions"].erase("main");
  return mxr::load_graph_text(g.dump(), "graphs/hand_ar.json", mxr::builtin_registry());
}

void run_hand_ar(const fs::path& dir) {
  const mxr::Graph graph = hand_ar_vision(dir);  // the scheduler keeps a reference
  mxr::Scheduler s(graph);
  s.open();
  s.run();
}

}  // namespace

TEST_CASE("hand_ar on the synthetic scene: hand sphere, collisions and marker pose against the truth" *
          doctest::timeout(300)) {
  const fs::path dir = fs::temp_directory_path() / ("mxr_test_hand_ar_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  run_hand_ar(dir);
  const auto true_hand = read_log(dir / "true_hand.jsonl"), spheres = read_log(dir / "spheres.jsonl"),
             true_marker = read_log(dir / "true_marker.jsonl"), found = read_log(dir / "found_markers.jsonl"),
             events = read_log(dir / "events.jsonl");
  fs::remove_all(dir);
  REQUIRE(true_hand.size() == 300);
  REQUIRE(spheres.size() == 300);
  REQUIRE(events.size() == 300);
  // One run, three checks (doctest would rerun the graph for each SUBCASE).

  const mxr::SyntheticArRenderer truth{mxr::SyntheticArOptions{}};  // the graph's source, as shipped
  const mxr::Rig& rig = truth.rig();
  const double f = rig.focal(), cx = rig.P1.at<double>(0, 2), cy = rig.P1.at<double>(1, 2);
  const cv::Size size = rig.image_size;
  auto project = [&](const cv::Point3d& p) { return cv::Point2d(f * p.x / p.z + cx, f * p.y / p.z + cy); };

  {  // the hand sphere's centre: within 3 % of the distance and 3 px, in >= 95 % of the
     // frames with the hand in view
    // In view: the true sphere's image circle lies inside the frame (a hand cut by the
    // image edge has no centre to find).
    int in_view = 0, good = 0;
    for (const auto& [seq, hands] : true_hand) {
      if (hands.empty()) continue;
      const cv::Point3d c = point(hands[0]["centre"]);
      const double r_px = f * hands[0]["radius"].get<double>() / c.z;
      const cv::Point2d at = project(c);
      if (at.x - r_px < 0 || at.y - r_px < 0 || at.x + r_px > size.width - 1 || at.y + r_px > size.height - 1) continue;
      ++in_view;
      const json& found_here = spheres.at(seq);
      if (found_here.empty()) continue;
      const cv::Point3d e = point(found_here[0]["centre"]);
      const double range_error = std::abs(cv::norm(e) - cv::norm(c)) / cv::norm(c);
      const double px_error = cv::norm(project(e) - at);
      good += range_error <= 0.03 && px_error <= 3.0;
    }
    MESSAGE(good << " of " << in_view << " frames with the hand in view within 3 % and 3 px");
    REQUIRE(in_view > 150);
    CHECK(good >= 0.95 * in_view);
  }

  {  // collision events start and end where the true hand sphere meets an arrow, +-1 frame
    // The truth: the true bounding sphere against each arrow's box at the true marker pose.
    const mxr::Scene scene = mxr::load_scene("scenes/hand_ar.json", "graphs");
    mxr::SceneState state = mxr::initial_state(std::make_shared<mxr::Scene>(scene));
    mxr::place_objects(mxr::Markers{truth.tag()}, state);
    int arrows = 0;
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      const mxr::SceneObject& object = scene.objects[k];
      if (!object.collide) continue;
      ++arrows;
      CAPTURE(object.name);
      std::vector<std::int64_t> true_enter, true_exit, enter, exit;
      bool was = false;
      for (const auto& [seq, hands] : true_hand) {
        const bool now = !hands.empty() && mxr::sphere_gap(object, state.objects[k], point(hands[0]["centre"]),
                                                           hands[0]["radius"].get<double>()) <= 0;
        if (now && !was) true_enter.push_back(seq);
        if (!now && was) true_exit.push_back(seq);
        was = now;
      }
      for (const auto& [seq, list] : events)
        for (const json& e : list)
          if (e["object"] == object.name) {
            if (e["kind"] == "enter") enter.push_back(seq);
            if (e["kind"] == "exit") exit.push_back(seq);
          }
      REQUIRE(true_enter.size() == 1);  // the path touches each arrow once
      REQUIRE(enter.size() == true_enter.size());
      REQUIRE(exit.size() == true_exit.size());
      for (std::size_t i = 0; i < enter.size(); ++i) {
        CHECK(std::abs(enter[i] - true_enter[i]) <= 1);
        CHECK(std::abs(exit[i] - true_exit[i]) <= 1);
      }
    }
    CHECK(arrows == 2);
  }

  {  // the marker's translation within 0.5 % of its distance, in every frame the tag is
     // not covered
    int unoccluded = 0;
    for (const auto& frame : true_marker) {
      const auto seq = frame.first;  // a variable, not a structured binding: CAPTURE's lambda takes it
      const json& tags = frame.second;
      if (tags.empty()) continue;
      ++unoccluded;
      CAPTURE(seq);
      const json& here = found.at(seq);
      REQUIRE(here.size() == 1);
      const cv::Point3d t = point(tags[0]["translation"]), e = point(here[0]["translation"]);
      CHECK(cv::norm(e - t) <= 0.005 * cv::norm(t));
    }
    MESSAGE(unoccluded << " frames with the tag uncovered");
    CHECK(unoccluded > 120);
  }
}

namespace {

// hand_ar's scene on black, drawn by render.scene at the marker poses from `markers`
// (cam.marker: the truth; tag.markers: the graph's), one PNG per seq in `dir`.
void render_scene_at(const std::string& markers, const fs::path& dir, int frames) {
  fs::create_directories(dir);
  const json g = {
      {"format", "mxr.graph"},
      {"version", 1},
      {"partitions", {{"vision", {{"threads", 2}}}, {"main", {{"main_thread", true}}}}},
      {"nodes",
       {{{"id", "cam"}, {"type", "source.synthetic_ar"}, {"partition", "vision"}, {"params", {{"count", frames}}}},
        {{"id", "tag"}, {"type", "marker.apriltag"}, {"partition", "vision"}, {"params", {{"tag_size", 0.08}}}},
        {{"id", "render"},
         {"type", "render.scene"},
         {"partition", "main"},
         {"params", {{"scene", fs::absolute("graphs/scenes/hand_ar.json").string()}, {"background", {0, 0, 0}}}}},
        {{"id", "save"}, {"type", "sink.image"}, {"partition", "vision"}, {"params", {{"path", (dir / "%06d.png").string()}}}}}},
      {"edges",
       {{{"from", "cam.left"}, {"to", "tag.image"}},
        {{"from", "cam.rig"}, {"to", "tag.rig"}},
        {{"from", markers}, {"to", "render.markers"}},
        {{"from", "cam.rig"}, {"to", "render.rig"}},
        {{"from", "render.image"}, {"to", "save.image"}}}}};
  const mxr::Graph graph = mxr::load_graph_text(g.dump(), "silhouette.json", mxr::builtin_registry());
  mxr::Scheduler s(graph);
  s.open();
  s.run();
}

}  // namespace

TEST_CASE("hand_ar's model is drawn where the true marker pose puts it: silhouettes within 1 px" * doctest::timeout(300)) {
  const fs::path dir = fs::temp_directory_path() / ("mxr_test_silhouette_" + std::to_string(getpid()));
  fs::remove_all(dir);
  // Frames 0-59: the tag alone, then the hand coming into view towards the right arrow.
  constexpr int kFrames = 60;
  render_scene_at("cam.marker", dir / "true", kFrames);
  render_scene_at("tag.markers", dir / "found", kFrames);
  int compared = 0, within = 0, with_truth = 0;
  for (int seq = 0; seq < kFrames; ++seq) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", seq);
    const cv::Mat t = cv::imread((dir / "true" / name).string()), e = cv::imread((dir / "found" / name).string());
    REQUIRE(!t.empty());
    REQUIRE(!e.empty());
    cv::Mat a, b;
    cv::cvtColor(t, a, cv::COLOR_BGR2GRAY);
    cv::cvtColor(e, b, cv::COLOR_BGR2GRAY);
    a = a > 0, b = b > 0;
    if (cv::countNonZero(a) == 0) continue;  // the tag covered: no true pose this frame
    ++with_truth;
    if (cv::countNonZero(b) == 0) continue;  // not found (the pose test counts those)
    ++compared;
    // Within 1 px: each silhouette inside the other grown by one pixel.
    cv::Mat grown_a, grown_b;
    const cv::Mat k = cv::Mat::ones(3, 3, CV_8U);
    cv::dilate(a, grown_a, k);
    cv::dilate(b, grown_b, k);
    const int out_a = cv::countNonZero(b & ~grown_a), out_b = cv::countNonZero(a & ~grown_b);
    CAPTURE(seq);
    CHECK(out_a == 0);
    CHECK(out_b == 0);
    within += out_a == 0 && out_b == 0;
  }
  fs::remove_all(dir);
  MESSAGE(within << " of " << compared << " frames within 1 px (" << with_truth << " with the tag uncovered)");
  CHECK(with_truth >= 40);
  CHECK(compared == with_truth);
}

TEST_CASE("bench_hand_ar's sequential loop computes what hand_ar computes: the same spheres and events" *
          doctest::timeout(300)) {
  const fs::path dir = fs::temp_directory_path() / ("mxr_test_hand_ar_loop_" + std::to_string(getpid()));
  fs::remove_all(dir);
  run_hand_ar(dir / "graph");
  const mxr::Graph graph = hand_ar_vision(dir / "loop");
  mxr::bench::HandArLoop loop(graph, false);
  CHECK(loop.run() == 300);
  for (const std::string log : {"spheres.jsonl", "events.jsonl"}) {
    CAPTURE(log);
    CHECK(mxr::bench::compare_logs((dir / "loop" / log).string(), (dir / "graph" / log).string()) == "");
  }
  // Not equal by being empty: the hand is found, and touches both arrows.
  int with_sphere = 0;
  std::set<std::string> entered;
  for (const auto& [seq, spheres] : read_log(dir / "loop" / "spheres.jsonl")) with_sphere += !spheres.empty();
  for (const auto& [seq, events] : read_log(dir / "loop" / "events.jsonl"))
    for (const json& e : events)
      if (e["kind"] == "enter") entered.insert(e["object"].get<std::string>());
  CHECK(with_sphere > 150);
  CHECK(entered == std::set<std::string>{"left_arrow", "right_arrow"});

  // And the comparison sees a difference.
  {
    std::ofstream(dir / "a.jsonl") << R"({"seq":0,"value":[]})" "\n" R"({"seq":1,"value":[{"radius":0.05}]})" "\n";
    std::ofstream(dir / "b.jsonl") << R"({"seq":0,"value":[]})" "\n" R"({"seq":1,"value":[{"radius":0.06}]})" "\n";
  }
  const std::string diff = mxr::bench::compare_logs((dir / "a.jsonl").string(), (dir / "b.jsonl").string());
  CHECK(diff.find("line 2: ") == 0);
  CHECK(diff.find("0.06") != std::string::npos);
  fs::remove_all(dir);
}
