// graphs/floating_ui.json as shipped (thesis 5.4) against source.synthetic_ar's truth: its
// vision nodes run unchanged (the render and the video left out), and the touches it
// logs are compared with the touches the same test makes on the exact hand.
//
// The truth, per frame: the true hand mask AND the pixels whose true disparity lies
// within the menu depth threshold (the scene's spheres' depths, the graph's margin),
// opened and boxed with the graph's own params, against each sphere's screen box through
// the rig's left camera. That is the thesis's test with a perfect foreground and a
// perfect disparity map, so what it checks is the vision: the learned foreground (with
// the hand's shadow in it), the block-matching disparity and the opening must give the
// same touches, give or take one frame at each start and end.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <unistd.h>

#include "nodes/body/bounding.hpp"
#include "nodes/interact/menu_hit.hpp"
#include "nodes/io/synthetic_ar.hpp"
#include "nodes/morph/morph.hpp"
#include "nodes/register_all.hpp"
#include "nodes/scene.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"

namespace fs = std::filesystem;
using mxr::json;

namespace {

json node_params(const json& graph, const std::string& id) {
  for (const json& n : graph["nodes"])
    if (n["id"] == id) return n.value("params", json::object());
  FAIL("floating_ui.json has no node '" << id << "'");
  return {};
}

// Runs floating_ui's vision part, its events log written to `events`.
void run_vision(json g, const fs::path& events) {
  const std::set<std::string> dropped = {"render", "video"};
  json nodes = json::array(), edges = json::array();
  for (json n : g["nodes"]) {
    if (dropped.count(n["id"])) continue;
    if (n["id"] == "events") n["params"]["path"] = events.string();
    nodes.push_back(n);
  }
  auto kept = [&](const json& e, const char* key) {
    const std::string end = e[key];
    return dropped.count(end.substr(0, end.find('.'))) == 0;
  };
  for (const json& e : g["edges"])
    if (kept(e, "from") && kept(e, "to")) edges.push_back(e);
  g["nodes"] = nodes;
  g["edges"] = edges;
  g["partitions"].erase("main");
  const mxr::Graph graph = mxr::load_graph_text(g.dump(), "graphs/floating_ui.json", mxr::builtin_registry());
  mxr::Scheduler s(graph);
  s.open();
  s.run();
}

struct Touches {
  std::vector<std::int64_t> enter, exit;
};

std::string show(const std::vector<std::int64_t>& seqs) {
  std::string s;
  for (std::int64_t q : seqs) s += std::to_string(q) + " ";
  return s;
}

}  // namespace

TEST_CASE("floating_ui on the synthetic scene: menu touches where the true hand within the menu depth meets a sphere" *
          doctest::timeout(300)) {
  std::ifstream in("graphs/floating_ui.json");
  const json g = json::parse(in);
  const fs::path log = fs::temp_directory_path() / ("mxr_test_floating_ui_" + std::to_string(getpid()) + ".jsonl");
  run_vision(g, log);
  std::map<std::string, Touches> found;
  int lines = 0;
  {
    std::ifstream events(log);
    for (std::string line; std::getline(events, line); ++lines) {
      const json j = json::parse(line);
      for (const json& e : j["value"]) {
        if (e["kind"] == "enter") found[e["object"]].enter.push_back(j["seq"]);
        if (e["kind"] == "exit") found[e["object"]].exit.push_back(j["seq"]);
      }
    }
  }
  fs::remove(log);
  REQUIRE(lines == 300);

  // The truth, with the graph's scene and params (source as shipped: only its count set).
  const mxr::SyntheticArRenderer truth{mxr::SyntheticArOptions{}};
  const json depth = node_params(g, "depth"), open = node_params(g, "open"), box = node_params(g, "box");
  REQUIRE(depth["scene"] == node_params(g, "hit")["scene"]);
  const mxr::Scene scene = mxr::load_scene(depth["scene"], "graphs");
  const std::vector<int> menu = mxr::menu_spheres(scene);
  const mxr::DepthRange range = mxr::menu_depth_range(scene, depth["margin"].get<double>());
  const double fb = truth.rig().focal() * truth.rig().baseline();
  const cv::Mat kernel = mxr::structuring_element(mxr::ElementShape::Ellipse, open["size"].get<int>());
  REQUIRE(open["shape"] == "ellipse");
  mxr::BlobOptions blob_options;
  blob_options.max_count = box["max_count"].get<int>();
  blob_options.min_area = box["min_area"].get<double>();
  const mxr::CameraModel camera = mxr::rectified_left_camera(truth.rig());

  mxr::SceneState state = mxr::initial_state(std::make_shared<const mxr::Scene>(scene));
  std::map<std::string, Touches> expected;
  mxr::SyntheticArFrame frame;
  cv::Mat within, opened;
  for (std::int64_t seq = 0; seq < 300; ++seq) {
    truth.render(seq, frame);
    within = frame.hand_mask & (frame.disparity >= fb / range.far) & (frame.disparity <= fb / range.near);
    mxr::morph(within, mxr::MorphOp::Open, kernel, open.value("iterations", 1), opened);
    mxr::Events events;
    mxr::menu_hits(mxr::find_blobs(opened, blob_options), camera, menu, 1.0 / 30, state, events);
    for (const mxr::Event& e : events) {
      if (e.kind == "enter") expected[e.object].enter.push_back(seq);
      if (e.kind == "exit") expected[e.object].exit.push_back(seq);
    }
  }

  for (int i : menu) {
    const std::string& name = scene.objects[static_cast<std::size_t>(i)].name;
    CAPTURE(name);
    const Touches& t = expected[name];
    const Touches& f = found[name];
    MESSAGE(name << ": true enter " << show(t.enter) << "exit " << show(t.exit) << "| found enter " << show(f.enter)
                 << "exit " << show(f.exit));
    REQUIRE(!t.enter.empty());  // the hand's path passes every sphere of the menu
    REQUIRE(f.enter.size() == t.enter.size());
    REQUIRE(f.exit.size() == t.exit.size());
    for (std::size_t k = 0; k < t.enter.size(); ++k) CHECK(std::abs(f.enter[k] - t.enter[k]) <= 1);
    for (std::size_t k = 0; k < t.exit.size(); ++k) CHECK(std::abs(f.exit[k] - t.exit[k]) <= 1);
  }
}
