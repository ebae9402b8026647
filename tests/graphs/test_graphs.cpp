// Every graph in graphs/ validates and runs headless on its shipped default input (a graph
// file meant as a node of others, graphs/parts/, loads as one).
// Graphs that read ../shared/data are skipped, saying so, where the data is absent.
#include <doctest/doctest.h>

#include <filesystem>
#include <set>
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
  if (f == "graphs/calibrate_stereo.json") return -1;  // needs min_views board views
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
    mxr::RunOptions options;
    options.max_frames = cap;
    mxr::Scheduler s(g, options);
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

namespace {

// The words of one shell command line as sh splits them: '...' and "..." quoting, \x.
std::vector<std::string> shell_words(const std::string& line) {
  std::vector<std::string> words;
  std::string word;
  bool in_word = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == ' ' || c == '\t') {
      if (in_word) words.push_back(word), word.clear(), in_word = false;
    } else if (c == '\'' || c == '"') {
      const std::size_t end = line.find(c, i + 1);
      REQUIRE(end != std::string::npos);
      word += line.substr(i + 1, end - i - 1);
      i = end;
      in_word = true;
    } else if (c == '\\' && i + 1 < line.size()) {
      word += line[++i];
      in_word = true;
    } else {
      word += c;
      in_word = true;
    }
  }
  if (in_word) words.push_back(word);
  return words;
}

}  // namespace

TEST_CASE("README, Live cameras: every graphrun command there loads with its --set (running it needs the cameras)") {
  const std::string readme = read("README.md");
  const std::size_t section = readme.find("\n## Live cameras");
  REQUIRE(section != std::string::npos);
  const std::size_t begin = readme.find("```sh\n", section), end = readme.find("```\n", begin + 6);
  REQUIRE(end != std::string::npos);
  std::istringstream block(readme.substr(begin + 6, end - begin - 6));
  std::vector<std::string> commands;
  std::string line, command;
  while (std::getline(block, line)) {
    if (auto hash = line.find(" #"); hash != std::string::npos) line.resize(hash);
    const bool continued = !line.empty() && line.back() == '\\';
    command += continued ? line.substr(0, line.size() - 1) : line;
    if (!continued) commands.push_back(command), command.clear();
  }
  std::set<std::string> graphs;
  for (const std::string& c : commands) {
    std::vector<std::string> words = shell_words(c);
    if (words.size() < 3 || words[0] != "build/bin/graphrun" || words[1] != "run") continue;
    CAPTURE(c);
    std::vector<std::string> sets;
    for (std::size_t i = 3; i + 1 < words.size(); ++i)
      if (words[i] == "--set") sets.push_back(words[++i]);
    CHECK(!sets.empty());
    try {
      mxr::load_graph_file(words[2], mxr::builtin_registry(), sets);
    } catch (const mxr::GraphError& e) {
      FAIL_CHECK(e.what());
    }
    graphs.insert(words[2]);
  }
  // One command for each application, and calibration.
  CHECK(graphs == std::set<std::string>{"graphs/calibrate_stereo.json", "graphs/depth_map.json", "graphs/floating_ui.json",
                                        "graphs/hand_ar.json", "graphs/marker_ar.json"});
}
