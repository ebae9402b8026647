// Every graph in graphs/ validates and runs headless on its shipped default input (a graph
// file meant as a node of others, graphs/parts/, loads as one).
// Graphs that read ../shared/data are skipped, saying so, where the data is absent.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "nodes/register_all.hpp"
#include "nodes/scene.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"
#include "runtime/schema.hpp"

namespace fs = std::filesystem;

namespace {

// Graph files, and the scene files (format "mxr.scene") the graphs read.
std::vector<fs::path> shipped(const std::string& format) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator("graphs")) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    if (mxr::json::parse(in, nullptr, false).value("format", "") == format) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<fs::path> shipped_graphs() { return shipped("mxr.graph"); }

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

// Graphs run 3 frames, except those that need their whole (small) input to mean anything.
std::int64_t frames_for(const fs::path& f) {
  if (f == "graphs/calibrate.json") return -1;  // needs min_views board views
  return 3;
}

TEST_CASE("graphs/: every file validates, carries $schema, and runs (3 frames, or all)" * doctest::timeout(600)) {
  auto files = shipped_graphs();
  REQUIRE(files.size() >= 2);
  for (const fs::path& f : files) {
    CAPTURE(f.string());
    std::string text = read(f);
    const mxr::json doc = mxr::json::parse(text, nullptr, false);
    fs::path schema = f.parent_path() / doc.value("$schema", "");
    CHECK(fs::weakly_canonical(schema) == fs::weakly_canonical("schemas/graph.schema.json"));
    if (mxr::is_graph_part(doc)) {  // a node of other graphs (graphs/parts/): loads as one
      CHECK_NOTHROW(mxr::load_graph_part(f.string(), mxr::builtin_registry()));
      continue;
    }
    mxr::Graph g;
    REQUIRE_NOTHROW(g = mxr::load_graph_text(text, f.string(), mxr::builtin_registry()));
    if (text.find("../shared/data") != std::string::npos && !fs::exists("../shared/data")) {
      MESSAGE("skipping the run of " << f.string() << ": ../shared/data is absent");
      continue;
    }
    std::int64_t cap = frames_for(f);
    mxr::Scheduler s(g, {cap});
    REQUIRE_NOTHROW(s.open());
    REQUIRE_NOTHROW(s.run());
    mxr::RunStats stats = s.stats();
    CHECK(stats.frames > 0);
    if (cap >= 0) CHECK(stats.frames <= cap);
    for (const auto& n : stats.nodes) CHECK_MESSAGE(n.errors == 0, n.id);
  }
}

TEST_CASE("graphs/: every file is a graph or a scene, and every scene loads") {
  std::size_t json_files = 0;
  for (const auto& e : fs::recursive_directory_iterator("graphs")) json_files += e.path().extension() == ".json";
  const auto scenes = shipped("mxr.scene");
  CHECK(shipped_graphs().size() + scenes.size() == json_files);
  for (const fs::path& f : scenes) {
    CAPTURE(f.string());
    CHECK(mxr::check_scene_param(f.string()) == "");
  }
}

TEST_CASE("schemas/graph.schema.json is the file format graphrun knows") {
  mxr::json file = mxr::json::parse(read("schemas/graph.schema.json"));
  CHECK(file == mxr::graph_schema());
}
