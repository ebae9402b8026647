// graphrun as a user meets it: exit codes 0 / 1 / 2, messages on stderr, JSON outputs,
// and SIGINT draining a running graph.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "runtime/port_types.hpp"
#include "tests/cli/graphrun_process.hpp"

extern char** environ;
namespace fs = std::filesystem;
using mxr::json;
using mxr::testing::graphrun;
using mxr::testing::Result;
using mxr::testing::scratch;
using mxr::testing::slurp;

namespace {

fs::path write(const std::string& name, const std::string& text) {
  fs::path p = scratch() / name;
  std::ofstream(p) << text;
  return p;
}

int count_lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST_CASE("validate: a file with five mistakes gets all five, with file:line:col and pointers, exit 2" * doctest::timeout(60)) {
  fs::path f = write("five.json", R"({"format": "mxr.graph", "version": 1,
"nodes": [
  {"id": "cam", "type": "source.test_pattern", "params": {"widht": 320, "fps": -3}},
  {"id": "cam", "type": "sink.null"},
  {"id": "bm", "type": "stereo.block_match", "params": {"num_disparities": 60}},
  {"id": "out", "type": "sink.nul"}
],
"edges": [{"from": "cam.image", "to": "bm.left"}, {"from": "cam.image", "to": "bm.right"}]})");
  Result r = graphrun({"validate", f.string()});
  CHECK(r.code == 2);
  INFO(r.err);
  CHECK(count_lines(r.err) == 5);
  std::string p = f.string();
  CHECK(r.err.find(p + ":3:59: /nodes/0/params/widht: node 'cam' (source.test_pattern): unknown param 'widht'") != std::string::npos);
  CHECK(r.err.find(p + ":3:80: /nodes/0/params/fps: node 'cam' (source.test_pattern): must be in [0, 1000] (got -3)") != std::string::npos);
  CHECK(r.err.find(p + ":4:10: /nodes/1/id: node 'cam' (sink.null): duplicate node id (first at " + p + ":3:10)") != std::string::npos);
  CHECK(r.err.find(p + ":5:76: /nodes/2/params/num_disparities: node 'bm' (stereo.block_match): must be a multiple of 16 (got 60)") != std::string::npos);
  CHECK(r.err.find(p + ":6:25: /nodes/3/type: node 'out': unknown node type 'sink.nul' (did you mean 'sink.null'?)") != std::string::npos);
}

TEST_CASE("validate: rules across params (sgm p2 > p1, colour s_min <= s_max) are load errors, exit 2" * doctest::timeout(60)) {
  fs::path f = write("rules.json", R"({"format": "mxr.graph", "version": 1,
"nodes": [
  {"id": "cam", "type": "source.synthetic_stereo"},
  {"id": "sgm", "type": "stereo.sgm", "params": {"p1": 50, "p2": 40}},
  {"id": "col", "type": "extract.colour", "params": {"s_min": 200, "s_max": 100}}
],
"edges": [{"from": "cam.left", "to": "sgm.left"}, {"from": "cam.right", "to": "sgm.right"},
          {"from": "cam.left", "to": "col.image"}]})");
  Result r = graphrun({"validate", f.string()});
  CHECK(r.code == 2);
  INFO(r.err);
  std::string p = f.string();
  CHECK(r.err == p + ":4:66: /nodes/1/params/p2: node 'sgm' (stereo.sgm): must be larger than p1 (got 40, p1 is 50)\n" +
                     p + ":5:77: /nodes/2/params/s_max: node 'col' (extract.colour): must be >= s_min (got 100, s_min is 200)\n");
}

TEST_CASE("run: an input path in a graph file resolves against the file's folder, from any working directory" * doctest::timeout(60)) {
  // A graph in a folder of its own reads a picture next to it; run from elsewhere.
  fs::path dir = scratch() / "elsewhere";
  fs::create_directories(dir / "pics");
  {
    Result made = graphrun({"run", "graphs/test_pattern.json", "--set", "video.path=" + (dir / "v.avi").string(),
                            "--set", "src.count=1", "--quiet"});
    REQUIRE(made.code == 0);
  }
  fs::path g = dir / "g.json";
  std::ofstream(g) << R"({"format": "mxr.graph", "version": 1,
"nodes": [{"id": "src", "type": "source.video", "params": {"path": "v.avi"}},
          {"id": "out", "type": "sink.jsonl", "params": {"path": ")" + (dir / "seen.jsonl").string() + R"("}}],
"edges": [{"from": "src.image", "to": "out.in"}]})";
  Result r = graphrun({"run", g.string(), "--quiet"});
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK(count_lines(slurp(dir / "seen.jsonl")) == 1);
}

TEST_CASE("run: --log-level, MXR_LOG_LEVEL, --quiet and --log-file" * doctest::timeout(60)) {
  // A node that logs at info: the camera source's 'stopped' warning needs hardware, so use
  // an input path that is fine and look for the runtime's own info line at start.
  fs::path log = scratch() / "run.log";
  Result r = graphrun({"run", "graphs/test_pattern.json", "--set", "video.path=" + (scratch() / "v.avi").string(),
                       "--set", "src.count=2", "--log-level", "debug", "--log-file", log.string()});
  CHECK(r.code == 0);
  INFO(r.err);
  CHECK(r.err.find("debug [mxr] opened 2 nodes") != std::string::npos);
  CHECK(slurp(log).find("[debug] [mxr] opened 2 nodes") != std::string::npos);
  r = graphrun({"run", "graphs/test_pattern.json", "--set", "video.path=" + (scratch() / "v.avi").string(),
                "--set", "src.count=2", "--quiet"});
  CHECK(r.code == 0);
  CHECK(r.err.empty());
  r = graphrun({"run", "graphs/test_pattern.json", "--log-level", "loud"});
  CHECK(r.code == 2);
  Result env = graphrun({"run", "graphs/test_pattern.json", "--set",
                         "video.path=" + (scratch() / "v.avi").string(), "--set", "src.count=2"},
                        {"MXR_LOG_LEVEL=debug"});
  CHECK(env.err.find("debug [mxr] opened 2 nodes") != std::string::npos);
}

TEST_CASE("validate: shipped graphs are fine, exit 0" * doctest::timeout(60)) {
  Result r = graphrun({"validate", "graphs/hand_ar.json", "graphs/test_pattern.json"});
  CHECK(r.code == 0);
  CHECK(r.out == "graphs/hand_ar.json: ok\ngraphs/test_pattern.json: ok\n");
}

TEST_CASE("run: --set, --frames, --stats-json and --trace" * doctest::timeout(60)) {
  fs::path stats = scratch() / "stats.json", trace = scratch() / "trace.json";
  fs::path video = scratch() / "tp.avi";
  Result r = graphrun({"run", "graphs/test_pattern.json", "--set", "video.path=" + video.string(), "--set", "src.width=64",
                       "--set", "src.height=48", "--frames", "7", "--stats-json", stats.string(), "--trace", trace.string(),
                       "--quiet"});
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());
  json s = json::parse(slurp(stats));
  CHECK(s["frames"] == 7);
  CHECK(s["nodes"]["src"]["type"] == "source.test_pattern");
  CHECK(s["nodes"]["video"]["fired"] == 7);
  for (const char* key : {"dropped", "mean_ms", "p50_ms", "p99_ms"}) CHECK(s["nodes"]["video"].contains(key));
  CHECK(s["latency_ms"]["p50"].get<double>() > 0);
  // The process's CPU over the run (at least the encoder's), and its resident peak.
  CHECK(s["cpu_s"].get<double>() > 0);
  CHECK(s["cpu_s"].get<double>() < 60);
  CHECK(s["peak_rss_kb"].get<std::int64_t>() > 1024);
  json t = json::parse(slurp(trace));
  // 7 firings of each node, and each node's close() at end of stream.
  REQUIRE(t["traceEvents"].size() == 16);
  CHECK(t["traceEvents"][0]["ph"] == "X");
  int closes = 0;
  for (const auto& e : t["traceEvents"]) closes += e["name"] == "video (close)" || e["name"] == "src (close)";
  CHECK(closes == 2);
  CHECK(fs::file_size(video) > 0);
}

TEST_CASE("run: a join of two sources of different lengths ends, exit 0, the longer source stopped" * doctest::timeout(60)) {
  // Issue 11 section 3 as reported: count 10 into one input of the block matcher, count 100
  // into the other. It used to end with "scheduler stalled with no queue to relieve", exit 1.
  fs::path f = write("unequal_join.json", R"({"format": "mxr.graph", "version": 1,
"partitions": {"pool": {"threads": 2}},
"nodes": [{"id": "l", "type": "source.test_pattern", "partition": "pool", "params": {"width": 64, "height": 48, "count": 10}},
          {"id": "r", "type": "source.test_pattern", "partition": "pool", "params": {"width": 64, "height": 48, "count": 100}},
          {"id": "bm", "type": "stereo.block_match", "partition": "pool"},
          {"id": "out", "type": "sink.null", "partition": "pool"}],
"edges": [{"from": "l.image", "to": "bm.left"}, {"from": "r.image", "to": "bm.right"},
          {"from": "bm.disparity", "to": "out.in"}]})");
  fs::path stats = scratch() / "unequal_stats.json";
  Result r = graphrun({"run", f.string(), "--quiet", "--stats-json", stats.string()});
  CHECK(r.err.empty());
  REQUIRE(r.code == 0);
  json s = json::parse(slurp(stats));
  CHECK(s["nodes"]["bm"]["fired"] == 10);
  CHECK(s["nodes"]["out"]["fired"] == 10);
  CHECK(s["nodes"]["r"]["fired"].get<int>() < 100);
  // What the longer source sent after seq 9 is dropped at the join, and counted there.
  json right = s["edges"][1];
  CHECK(right["from"] == "r.image");
  CHECK(right["queued"] == 0);
  CHECK(right["dropped"].get<int>() == right["pushed"].get<int>() - 10);
  CHECK(s["nodes"]["bm"]["dropped"] == right["dropped"]);
}

TEST_CASE("run: an invalid --set is exit 2, a node failing to open is exit 1 naming it" * doctest::timeout(60)) {
  Result bad = graphrun({"run", "graphs/test_pattern.json", "--set", "src.width=huge"});
  CHECK(bad.code == 2);
  CHECK(bad.err == "--set src.width=huge: /nodes/0/params/width: node 'src' (source.test_pattern): expected an integer, got string \"huge\"\n");
  fs::path f = write("missing.json", R"({"format": "mxr.graph", "version": 1,
"nodes": [{"id": "frames", "type": "source.images", "params": {"pattern": "no/such/*.png"}},
          {"id": "out", "type": "sink.null"}],
"edges": [{"from": "frames.image", "to": "out.in"}]})");
  Result missing = graphrun({"run", f.string()});
  CHECK(missing.code == 1);
  // The pattern is relative to the graph file's folder.
  CHECK(missing.err == f.string() + ": node 'frames' (source.images): no files match '" +
                           (f.parent_path() / "no/such/*.png").string() + "'\n");
  Result usage = graphrun({"run"});
  CHECK(usage.code == 2);
  Result none = graphrun({"run", "no/such.json"});
  CHECK(none.code == 2);
  CHECK(none.err == "no/such.json: cannot open graph file\n");
}

TEST_CASE("nodes, describe, dot and schema" * doctest::timeout(60)) {
  Result nodes = graphrun({"nodes", "--json"});
  REQUIRE(nodes.code == 0);
  json all = json::parse(nodes.out);
  CHECK(all.size() >= 30);
  Result d = graphrun({"describe", "source.test_pattern", "--json"});
  REQUIRE(d.code == 0);
  json j = json::parse(d.out);
  CHECK(j["type"] == "source.test_pattern");
  CHECK(j["outputs"][0] == json({{"name", "image"}, {"type", "image.bgr8"}, {"doc", "the frame"}, {"type_param", nullptr}}));
  bool found = false;
  for (const auto& p : j["params"])
    if (p["name"] == "pattern") {
      found = true;
      CHECK(p["type"] == "enum");
      CHECK(p["enum"] == json({"bars", "checkerboard", "ball", "noise"}));
      CHECK(p["default"] == "ball");
    }
  CHECK(found);
  for (const char* key : {"name", "type", "default", "min", "max", "enum", "unit", "doc"}) CHECK(j["params"][0].contains(key));
  CHECK(graphrun({"describe", "no.such"}).code == 2);
  Result dot = graphrun({"dot", "graphs/hand_ar.json"});
  CHECK(dot.code == 0);
  CHECK(dot.out.rfind("digraph \"hand_ar\" {", 0) == 0);
  CHECK(dot.out.find("\"cam\" -> \"disparity\"") != std::string::npos);
  Result schema = graphrun({"schema"});
  REQUIRE(schema.code == 0);
  json s = json::parse(schema.out);
  CHECK(s["$defs"].contains("params.stereo.block_match"));
  CHECK(s["$defs"]["params.source.counter"]["properties"]["count"]["minimum"] == -1);
}

TEST_CASE("SIGINT stops the sources, drains, prints stats, exits 0" * doctest::timeout(60)) {
  fs::path lines = scratch() / "endless.jsonl";
  fs::remove(lines);
  fs::path f = write("endless.json", R"({"format": "mxr.graph", "version": 1,
"nodes": [{"id": "src", "type": "source.counter", "params": {"count": -1, "fps": 200}},
          {"id": "out", "type": "sink.jsonl", "params": {"path": ")" + lines.string() + R"("}}],
"edges": [{"from": "src.value", "to": "out.in"}]})");
  fs::path out = scratch() / "sigint.out";
  std::string path = f.string();
  std::vector<std::string> args = {GRAPHRUN, "run", path, "--stats", "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, GRAPHRUN, &actions, nullptr, argv.data(), environ) == 0);
  // Interrupt once the graph is running (a line written), not while the process starts.
  while (!fs::exists(lines) || fs::file_size(lines) == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  std::string text = slurp(out);
  CHECK(text.find("source.counter") != std::string::npos);
  CHECK(text.find("frames in") != std::string::npos);
}
