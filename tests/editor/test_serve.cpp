// graphrun serve's API without a browser: every endpoint, the token, the Origin and Host
// checks, no file written outside the open file's folder, and runs: run / stop, the event
// stream, previews.
#include <doctest/doctest.h>
#include <httplib.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "runtime/graph_format.hpp"

extern char** environ;
namespace fs = std::filesystem;
using mxr::json;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// `graphrun serve` on a scratch folder holding a copy of a graph, on a free port.
class Served {
 public:
  // `graph`: a file under the repo to copy into SCRATCH/graphs/, with the scenes/ and
  // parts/ folders beside it when it names a file there, and open ("" opens none).
  explicit Served(const std::string& graph, std::vector<std::string> extra = {}) {
    static int counter = 0;
    dir_ = fs::temp_directory_path() / ("mxr_test_serve_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "graphs");
    std::vector<std::string> args = {GRAPHRUN, "serve", "--port", "0"};
    if (!graph.empty()) {
      file_ = dir_ / "graphs" / fs::path(graph).filename();
      fs::copy_file(graph, file_);
      for (const char* folder : {"scenes", "parts"})
        if (read(graph).find(std::string(folder) + "/") != std::string::npos)
          fs::copy(fs::path(graph).parent_path() / folder, dir_ / "graphs" / folder, fs::copy_options::recursive);
      args.push_back(file_.string());
    }
    for (auto& a : extra) args.push_back(std::move(a));
    int pipefd[2];
    REQUIRE(pipe(pipefd) == 0);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipefd[1], STDERR_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipefd[0]);
    posix_spawn_file_actions_addchdir_np(&actions, (dir_ / "graphs").c_str());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    REQUIRE(posix_spawn(&pid_, GRAPHRUN, &actions, nullptr, argv.data(), environ) == 0);
    posix_spawn_file_actions_destroy(&actions);
    close(pipefd[1]);
    err_ = pipefd[0];
    std::smatch m;
    static const std::regex ready(R"(at http://127\.0\.0\.1:(\d+)/\n.*token for scripts[^:]*: ([0-9a-f]{32})\n)");
    auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!std::regex_search(log_, m, ready)) {
      REQUIRE_MESSAGE(std::chrono::steady_clock::now() < until, "graphrun serve printed no address: " << log_);
      REQUIRE_MESSAGE(drain(200), "graphrun serve ended: " << log_);
    }
    port_ = std::stoi(m[1]);
    token_ = m[2];
  }
  ~Served() {
    kill(pid_, SIGTERM);  // as SIGINT, which a shell may have left ignored
    // It drains and exits; one that does not is a failure, not a hung test.
    auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    int status = 0;
    bool exited = false;
    while (!(exited = waitpid(pid_, &status, WNOHANG) == pid_) && std::chrono::steady_clock::now() < until) drain(100);
    if (!exited) {
      const std::string why = "graphrun serve did not stop within 20 s of SIGTERM: " + log_;
      FAIL_CHECK(why);
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
    }
    close(err_);
    fs::remove_all(dir_);
  }

  // Reads what graphrun printed; false at end of file.
  bool drain(int timeout_ms) {
    pollfd p{err_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return true;
    char buf[4096];
    ssize_t n = ::read(err_, buf, sizeof buf);
    if (n <= 0) return false;
    log_.append(buf, static_cast<std::size_t>(n));
    return true;
  }

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(20, 0);
    return c;
  }
  httplib::Headers with_token() const { return {{"X-MXR-Token", token_}}; }

  const fs::path& dir() const { return dir_; }
  const fs::path& file() const { return file_; }
  const std::string& token() const { return token_; }
  int port() const { return port_; }
  std::string log() {
    drain(0);
    return log_;
  }

 private:
  fs::path dir_, file_;
  pid_t pid_ = -1;
  int err_ = -1, port_ = 0;
  std::string token_, log_;
};

std::string percent_encoded(const std::string& s) {
  std::string out;
  char hex[4];
  for (unsigned char ch : s) {
    if (std::isalnum(ch) || ch == '.' || ch == '_' || ch == '-') {
      out += static_cast<char>(ch);
    } else {
      std::snprintf(hex, sizeof hex, "%%%02X", ch);
      out += hex;
    }
  }
  return out;
}

json body(const httplib::Result& r) {
  REQUIRE(r);
  return json::parse(r->body);
}

// GET /api/events read on a thread of its own: the events as they come.
class EventStream {
 public:
  struct Event {
    std::string name;
    json data;
  };
  using Until = std::function<bool(const std::vector<Event>&)>;

  explicit EventStream(const Served& s) : client_(s.client()) {
    reader_ = std::thread([this] {
      std::string pending;
      client_.Get("/api/events", [&](const char* data, std::size_t size) {
        pending.append(data, size);
        for (std::size_t end; (end = pending.find("\n\n")) != std::string::npos; pending.erase(0, end + 2)) {
          std::string frame = pending.substr(0, end);
          if (frame.rfind("event: ", 0) != 0) continue;  // a heartbeat comment
          std::size_t nl = frame.find('\n');
          bool data = nl != std::string::npos && frame.compare(nl + 1, 6, "data: ") == 0;
          std::lock_guard lock(mutex_);
          events_.push_back({frame.substr(7, nl - 7), data ? json::parse(frame.substr(nl + 7), nullptr, false) : json()});
          arrived_.notify_all();
        }
        return !closing_.load();
      });
    });
  }
  ~EventStream() {
    closing_ = true;  // the reader returns at the next event or heartbeat (1 s)
    reader_.join();
  }

  // Waits (at most `seconds`) until `until` holds for the events so far; a copy of them.
  std::vector<Event> wait(const Until& until, int seconds = 30) {
    std::unique_lock lock(mutex_);
    bool met = arrived_.wait_for(lock, std::chrono::seconds(seconds), [&] { return until(events_); });
    REQUIRE_MESSAGE(met, "not in the event stream after " << seconds << " s: " << dump_locked());
    return events_;
  }

 private:
  std::string dump_locked() const {
    std::string out;
    for (const Event& e : events_) out += e.name + " " + e.data.dump() + "\n";
    return out;
  }

  httplib::Client client_;
  std::thread reader_;
  std::atomic<bool> closing_{false};
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<Event> events_;
};

std::vector<EventStream::Event> named(const std::vector<EventStream::Event>& events, const std::string& name) {
  std::vector<EventStream::Event> out;
  for (const auto& e : events)
    if (e.name == name) out.push_back(e);
  return out;
}

// The `end` event of run `run`, when there is one.
const json* end_of(const std::vector<EventStream::Event>& events, int run) {
  for (const auto& e : events)
    if (e.name == "end" && e.data["run"] == run) return &e.data;
  return nullptr;
}

// A small graph that runs until stopped on CPU alone: a source feeding a slow node (so its
// queue fills), an image chain to blobs2d (a JSON preview), and a source.push nobody
// feeds (an output without packets).
json run_graph() {
  return json::parse(R"({
    "format": "mxr.graph", "version": 1, "name": "serve_run",
    "nodes": [
      {"id": "src", "type": "source.test_pattern", "params": {"pattern": "ball", "width": 160, "height": 120, "count": 100}},
      {"id": "slow", "type": "util.fault", "params": {"sleep_us": 20000}},
      {"id": "colour", "type": "extract.colour"},
      {"id": "bbox", "type": "body.bounding_box"},
      {"id": "quiet", "type": "source.push", "params": {"type": "blobs2d"}},
      {"id": "end_slow", "type": "sink.null"},
      {"id": "end_bbox", "type": "sink.null"},
      {"id": "end_quiet", "type": "sink.null"}
    ],
    "edges": [
      {"from": "src.image", "to": "slow.in"}, {"from": "slow.out", "to": "end_slow.in"},
      {"from": "src.image", "to": "colour.image"}, {"from": "colour.mask", "to": "bbox.mask"},
      {"from": "bbox.blobs", "to": "end_bbox.in"}, {"from": "quiet.out", "to": "end_quiet.in"}
    ]
  })");
}

httplib::Result post_run(httplib::Client& c, const Served& s, const json& request) {
  return c.Post("/api/run", s.with_token(), request.dump(), "application/json");
}

}  // namespace

TEST_CASE("serve: GET /api/nodes gives every node type's describe object and the port type hierarchy" * doctest::timeout(120)) {
  Served s("graphs/hand_ar.json");
  auto r = s.client().Get("/api/nodes");
  REQUIRE(r);
  CHECK(r->status == 200);
  json j = json::parse(r->body);
  REQUIRE(j["types"].is_array());
  CHECK(j["types"].size() >= 30);
  bool seen_bm = false, seen_typed_output = false;
  for (const json& t : j["types"]) {
    for (const char* key : {"type", "doc", "inputs", "outputs", "params"}) CHECK(t.contains(key));
    if (t["type"] == "stereo.block_match") {
      seen_bm = true;
      bool block_size = false;
      for (const json& p : t["params"])
        if (p["name"] == "block_size") {
          block_size = true;
          CHECK(p["min"] == 5);
          CHECK(p["max"].is_number());
          CHECK(p["type"] == "int");
          CHECK(p["unit"] == "px");
        }
      CHECK(block_size);
    }
    for (const json& o : t["outputs"])
      if (!o["type_param"].is_null()) {
        seen_typed_output = true;
        CHECK(o["type_by_value"].is_object());
      }
  }
  CHECK(seen_bm);
  CHECK(seen_typed_output);
  std::map<std::string, json> parents;
  for (const json& p : j["port_types"]) parents[p["name"]] = p["parent"];
  CHECK(parents.at("mask") == "image.gray8");
  CHECK(parents.at("image.gray8") == "image");
  CHECK(parents.at("disparity").is_null());
  CHECK(j["any"] == "any");
}

TEST_CASE("serve: GET /api/graph is the file as on disk; PUT writes it back in the canonical layout" * doctest::timeout(120)) {
  Served s("graphs/hand_ar.json");
  std::string original = read(s.file());
  auto c = s.client();
  auto got = c.Get("/api/graph");
  REQUIRE(got);
  CHECK(got->status == 200);
  CHECK(got->body == original);

  // The same document in another layout (what a browser's JSON.stringify sends).
  std::string compact = json::parse(original).dump();
  auto put = c.Put("/api/graph", s.with_token(), compact, "application/json");
  REQUIRE(put);
  CHECK(put->status == 200);
  CHECK(body(put)["file"] == "hand_ar.json");
  CHECK(body(put)["bytes"] == original.size());
  CHECK(read(s.file()) == original);

  // An edit lands in the canonical layout.
  json doc = json::parse(original);
  doc["name"] = "hand_ar_edited";
  REQUIRE(c.Put("/api/graph", s.with_token(), doc.dump(), "application/json")->status == 200);
  CHECK(read(s.file()) == mxr::format_graph(doc));
  CHECK(c.Get("/api/graph")->body == mxr::format_graph(doc));

  // A body that is not JSON is refused with where, and writes nothing.
  auto bad = c.Put("/api/graph", s.with_token(), "{\"nodes\": [1,]}", "application/json");
  REQUIRE(bad);
  CHECK(bad->status == 400);
  CHECK(body(bad)["error"].get<std::string>().find("hand_ar.json:1:14: /nodes/1: parse error") == 0);
  CHECK(body(bad)["errors"][0]["line"] == 1);
  CHECK(read(s.file()) == mxr::format_graph(doc));
}

TEST_CASE("serve: a change without the session's token is refused (401) and writes nothing" * doctest::timeout(120)) {
  Served s("graphs/test_pattern.json");
  std::string original = read(s.file());
  auto c = s.client();
  std::string doc = R"({"format": "mxr.graph", "version": 1, "nodes": []})";
  auto none = c.Put("/api/graph", doc, "application/json");
  REQUIRE(none);
  CHECK(none->status == 401);
  auto wrong = c.Put("/api/graph", {{"X-MXR-Token", std::string(32, '0')}}, doc, "application/json");
  REQUIRE(wrong);
  CHECK(wrong->status == 401);
  CHECK(c.Post("/api/validate", doc, "application/json")->status == 401);
  CHECK(c.Post("/api/run", doc, "application/json")->status == 401);
  CHECK(c.Post("/api/stop", "", "application/json")->status == 401);
  CHECK(read(s.file()) == original);
  // The token opens them.
  CHECK(c.Post("/api/validate", s.with_token(), doc, "application/json")->status == 200);
}

TEST_CASE("serve: requests from another Origin, or naming another Host, are refused (403)" * doctest::timeout(120)) {
  Served s("graphs/test_pattern.json");
  std::string original = read(s.file());
  auto c = s.client();
  std::string self = "http://127.0.0.1:" + std::to_string(s.port());
  httplib::Headers evil = {{"Origin", "http://evil.example"}, {"X-MXR-Token", s.token()}};
  auto put = c.Put("/api/graph", evil, "{}", "application/json");
  REQUIRE(put);
  CHECK(put->status == 403);
  CHECK(body(put)["error"] == "requests from http://evil.example are refused");
  CHECK(c.Get("/api/graph", {{"Origin", "http://evil.example"}})->status == 403);
  CHECK(c.Get("/api/graph", {{"Origin", "http://localhost:" + std::to_string(s.port() + 1)}})->status == 403);
  CHECK(read(s.file()) == original);
  // DNS rebinding: a page from evil.example whose name now resolves to 127.0.0.1.
  auto rebound = c.Get("/api/graph", {{"Host", "evil.example:" + std::to_string(s.port())}});
  REQUIRE(rebound);
  CHECK(rebound->status == 403);
  // The server's own origin, under each loopback name.
  CHECK(c.Get("/api/graph", {{"Origin", self}})->status == 200);
  std::string localhost = "localhost:" + std::to_string(s.port());
  CHECK(c.Get("/api/graph", {{"Host", localhost}, {"Origin", "http://" + localhost}})->status == 200);
}

TEST_CASE("serve: PUT ?file= writes only a new NAME.json beside the open file" * doctest::timeout(120)) {
  Served s("graphs/test_pattern.json");
  auto c = s.client();
  std::string doc = R"({"format": "mxr.graph", "version": 1, "nodes": []})";
  write(s.dir() / "graphs" / "other.json", "{}\n");
  for (std::string name : {"../escape.json", "/tmp/escape.json", "sub/x.json", "..%2Fescape.json", ".hidden.json",
                                  "notes.txt", ".json", "a\\b.json"}) {
    CAPTURE(name);
    auto r = c.Put("/api/graph?file=" + percent_encoded(name), s.with_token(), doc, "application/json");
    REQUIRE(r);
    CHECK(r->status == 403);
  }
  CHECK(!fs::exists(s.dir() / "escape.json"));
  CHECK(!fs::exists("/tmp/escape.json"));
  auto exists = c.Put("/api/graph?file=other.json", s.with_token(), doc, "application/json");
  REQUIRE(exists);
  CHECK(exists->status == 409);
  CHECK(read(s.dir() / "graphs" / "other.json") == "{}\n");

  auto created = c.Put("/api/graph?file=mine.json", s.with_token(), doc, "application/json");
  REQUIRE(created);
  CHECK(created->status == 200);
  CHECK(read(s.dir() / "graphs" / "mine.json") == mxr::format_graph(json::parse(doc)));
  // The new file is the open one now: GET reads it, a plain PUT writes it.
  CHECK(body(c.Get("/api/session"))["file"] == "mine.json");
  CHECK(c.Get("/api/graph")->body == read(s.dir() / "graphs" / "mine.json"));
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(s.dir() / "graphs")) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  CHECK(left == std::vector<std::string>{"mine.json", "other.json", "test_pattern.json"});
}

TEST_CASE("serve: GET /api/files lists the folder's files for path params: no hidden ones, three folders down at most" * doctest::timeout(120)) {
  Served s("graphs/hand_ar.json");
  fs::path folder = s.dir() / "graphs";
  fs::create_directories(folder / "a" / "b" / "c");
  fs::create_directories(folder / ".hidden");
  write(folder / "a" / "b" / "two_down.png", "x");
  write(folder / "a" / "b" / "c" / "three_down.png", "x");
  write(folder / ".hidden" / "inside.json", "{}");
  write(folder / ".secret", "x");
  write(s.dir() / "beside_the_folder.json", "{}");
  fs::create_directory_symlink(s.dir(), folder / "up");  // not followed
  json files = body(s.client().Get("/api/files"));
  CHECK(files["truncated"] == false);
  std::vector<std::string> names = files["files"];
  CHECK(std::is_sorted(names.begin(), names.end()));
  auto has = [&](const std::string& n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  CHECK(has("hand_ar.json"));
  CHECK(has("scenes/hand_ar.json"));
  CHECK(has("a/b/two_down.png"));
  for (const std::string& n : names) {
    CAPTURE(n);
    CHECK(n.find("three_down") == std::string::npos);
    CHECK(n.find(".hidden") == std::string::npos);
    CHECK(n.find(".secret") == std::string::npos);
    CHECK(n.rfind("up/", 0) != 0);
    CHECK(n.find("beside_the_folder") == std::string::npos);
  }
}

TEST_CASE("serve: with no graph, GET /api/graph is 404 and the first save names a file in the current folder" * doctest::timeout(120)) {
  Served s("");
  auto c = s.client();
  CHECK(body(c.Get("/api/session"))["file"].is_null());
  CHECK(c.Get("/api/graph")->status == 404);
  std::string doc = R"({"format": "mxr.graph", "version": 1, "nodes": []})";
  CHECK(c.Put("/api/graph", s.with_token(), doc, "application/json")->status == 400);
  CHECK(c.Put("/api/graph?file=new.json", s.with_token(), doc, "application/json")->status == 200);
  CHECK(fs::exists(s.dir() / "graphs" / "new.json"));
}

TEST_CASE("serve: POST /api/validate gives the loader's problems as {pointer, node, line, col, message}" * doctest::timeout(120)) {
  Served s("graphs/hand_ar.json");
  auto c = s.client();
  json doc = json::parse(read(s.file()));
  auto ok = c.Post("/api/validate", s.with_token(), doc.dump(), "application/json");
  REQUIRE(ok);
  CHECK(ok->status == 200);
  CHECK(body(ok)["errors"] == json::array());

  doc["nodes"][1]["params"]["block_size"] = 4;    // disparity: out of range
  doc["nodes"][1]["params"]["num_disparities"] = 60;  // not a multiple of 16
  doc["edges"][0]["from"] = "cam.hand";               // spheres3d into an image input
  auto r = c.Post("/api/validate", s.with_token(), doc.dump(), "application/json");
  REQUIRE(r);
  json errors = body(r)["errors"];
  REQUIRE(errors.size() == 3);
  // Where each would be in the saved file (its canonical layout), in that order.
  std::string saved = mxr::format_graph(doc);
  std::vector<std::string> lines;
  for (std::istringstream in(saved); lines.emplace_back(), std::getline(in, lines.back());) {
  }
  CHECK(errors[0]["pointer"] == "/nodes/1/params/num_disparities");
  CHECK(errors[0]["node"] == "disparity");
  CHECK(errors[0]["message"] == "must be a multiple of 16 (got 60)");
  CHECK(errors[1]["pointer"] == "/nodes/1/params/block_size");
  CHECK(errors[1]["message"].get<std::string>().rfind("must be in [5, ", 0) == 0);
  CHECK(errors[1]["message"].get<std::string>().find("(got 4)") != std::string::npos);
  CHECK(errors[2]["pointer"] == "/edges/0");
  CHECK(errors[2]["message"].get<std::string>().rfind("type mismatch: cam.hand gives 'spheres3d', disparity.left expects '", 0) == 0);
  int line = errors[1]["line"], col = errors[1]["col"];
  CHECK(lines.at(line - 1).substr(col - 1, 1) == "4");
  CHECK(lines.at(errors[0]["line"].get<int>() - 1).find("\"num_disparities\": 60") != std::string::npos);

  auto syntax = c.Post("/api/validate", s.with_token(), "{\"nodes\": ", "application/json");
  REQUIRE(syntax);
  CHECK(body(syntax)["errors"].size() == 1);
  CHECK(body(syntax)["errors"][0]["line"] == 1);
}

// What a graph file used as a node shows in the editor, as `graphrun describe graph:FILE`
// gives it; a file that makes no node is an error on the node, not a node without ports.
TEST_CASE("serve: graph files as nodes: the folder's parts in /api/nodes, the ones a graph uses in /api/validate" * doctest::timeout(120)) {
  Served s("graphs/hand_ar.json");
  fs::path folder = s.dir() / "graphs";
  // Declares an output of a node it does not have.
  write(folder / "parts" / "broken.json",
        R"({"format": "mxr.graph", "version": 1, "outputs": {"out": {"from": "nobody.image"}}, "nodes": []})");
  write(folder / "parts" / ".hidden.json", read(folder / "parts" / "hand.json"));
  auto c = s.client();
  json api = body(c.Get("/api/nodes"));
  std::map<std::string, json> parts;
  for (const json& p : api["parts"]) parts[p["type"]] = p;
  // The shipped parts and the broken one; not the graphs that declare nothing (hand_ar
  // itself), nor the scene files, nor a hidden file.
  CHECK(parts.size() == 5);
  for (const char* t : {"graph:parts/hand.json", "graph:parts/v4l2_pair.json", "graph:parts/v4l2_stereo.json",
                        "graph:parts/v4l2_side_by_side.json", "graph:parts/broken.json"})
    CHECK_MESSAGE(parts.count(t), t);
  const json& hand = parts["graph:parts/hand.json"];
  CHECK(hand.value("error", json()).is_null());
  CHECK(hand["doc"].get<std::string>().rfind("The thesis's hand", 0) == 0);
  REQUIRE(hand["inputs"].size() == 3);
  CHECK(hand["inputs"][0]["name"] == "image");
  CHECK(hand["inputs"][0]["type"] == "image.bgr8");
  CHECK(hand["inputs"][0]["required"] == true);
  CHECK(hand["inputs"][2]["name"] == "rig");
  CHECK(hand["inputs"][2]["required"] == false);  // sphere.rig is optional
  std::map<std::string, std::string> outputs;
  for (const json& o : hand["outputs"]) outputs[o["name"]] = o["type"];
  CHECK(outputs == std::map<std::string, std::string>{{"spheres", "spheres3d"}, {"blobs", "blobs2d"}, {"mask", "mask"}});
  const json& h_min = hand["params"][0];
  CHECK(h_min["name"] == "h_min");
  CHECK(h_min["type"] == "int");
  CHECK(h_min["default"] == 0);
  CHECK(h_min["min"] == 0);
  CHECK(h_min["max"] == 179);
  CHECK(h_min["doc"] == "skin hue, lowest");
  // v4l2_stereo uses v4l2_pair: its params are the pair's and the rectifier's.
  CHECK(parts["graph:parts/v4l2_stereo.json"]["outputs"].size() == 3);
  const json& broken = parts["graph:parts/broken.json"];
  CHECK(broken["outputs"].empty());
  CHECK(broken["error"].get<std::string>().find("nobody") != std::string::npos);

  // A graph using parts: each graph:FILE type it names described, resolved as the loader
  // resolves it (against the file's folder); the broken and the missing one are errors on
  // their nodes.
  json doc = json::parse(read(s.file()));
  doc["nodes"].push_back({{"id", "bad"}, {"type", "graph:parts/broken.json"}});
  doc["nodes"].push_back({{"id", "gone"}, {"type", "graph:parts/missing.json"}});
  doc["nodes"].push_back({{"id", "hand2"}, {"type", "graph:./parts/../parts/hand.json"}, {"params", {{"h_min", 500}}}});
  json v = body(c.Post("/api/validate", s.with_token(), doc.dump(), "application/json"));
  REQUIRE(v["parts"].size() == 4);
  CHECK(v["parts"]["graph:parts/hand.json"] == hand);
  json other_spelling = v["parts"]["graph:./parts/../parts/hand.json"];
  other_spelling["type"] = "graph:parts/hand.json";
  CHECK(other_spelling == hand);
  CHECK(v["parts"]["graph:parts/broken.json"] == broken);
  CHECK(v["parts"]["graph:parts/missing.json"]["error"].get<std::string>().find("cannot open graph file") != std::string::npos);
  std::map<std::string, std::vector<std::string>> at;  // node -> pointers of its problems
  for (const json& e : v["errors"]) at[e["node"].is_string() ? e["node"].get<std::string>() : ""].push_back(e["pointer"]);
  const std::string n = std::to_string(doc["nodes"].size() - 3);
  CHECK(at["bad"] == std::vector<std::string>{"/nodes/" + n + "/type"});
  CHECK(at["gone"] == std::vector<std::string>{"/nodes/" + std::to_string(std::stoi(n) + 1) + "/type"});
  const std::string h = "/nodes/" + std::to_string(std::stoi(n) + 2);
  CHECK(std::count(at["hand2"].begin(), at["hand2"].end(), h + "/params/h_min") == 1);
  CHECK(at.count("hand") == 0);
}

TEST_CASE("serve: GET / is the editor's page with the session's token in it" * doctest::timeout(120)) {
  fs::path web = fs::temp_directory_path() / ("mxr_test_serve_web_" + std::to_string(getpid()));
  fs::create_directories(web / "assets");
  write(web / "index.html", "<meta name=\"mxr-token\" content=\"__MXR_TOKEN__\"><script src=\"./assets/app.js\"></script>");
  write(web / "assets" / "app.js", "console.log('editor')");
  {
    Served s("graphs/test_pattern.json", {"--web", web.string()});
    auto c = s.client();
    auto page = c.Get("/");
    REQUIRE(page);
    CHECK(page->status == 200);
    CHECK(page->body == "<meta name=\"mxr-token\" content=\"" + s.token() + "\"><script src=\"./assets/app.js\"></script>");
    auto js = c.Get("/assets/app.js");
    REQUIRE(js);
    CHECK(js->body == "console.log('editor')");
    CHECK(c.Get("/assets/../index.html")->status != 200);
    CHECK(c.Get("/assets/../../graphs/test_pattern.json")->status != 200);
  }
  fs::remove_all(web);
  {
    Served s("graphs/test_pattern.json", {"--web", (web / "absent").string()});
    auto page = s.client().Get("/");
    REQUIRE(page);
    CHECK(page->body.find("not built") != std::string::npos);
    CHECK(s.log().find("no front end in") != std::string::npos);
  }
}

TEST_CASE("serve: POST /api/run refuses a bad request or a graph with problems (400) with the loader's errors" * doctest::timeout(120)) {
  Served s("graphs/test_pattern.json");
  auto c = s.client();
  auto before = c.Get("/api/preview/src/image");
  REQUIRE(before);
  CHECK(before->status == 404);
  CHECK(body(before)["error"] == "nothing has run yet");
  for (std::string bad : {"[]", "{\"set\": []}", "{\"graph\": {}, \"set\": \"src.count=3\"}",
                          "{\"graph\": {}, \"set\": [3]}", "{\"graph\": {}, \"frames\": -2}", "{\"graph\": "}) {
    CAPTURE(bad);
    auto r = c.Post("/api/run", s.with_token(), bad, "application/json");
    REQUIRE(r);
    CHECK(r->status == 400);
    CHECK(body(r)["error"].is_string());
  }
  // Nested beyond the loader's limit: refused, not a stack overflow in the server.
  const std::string deep = "{\"graph\": " + std::string(200000, '[') + std::string(200000, ']') + "}";
  auto too_deep = c.Post("/api/run", s.with_token(), deep, "application/json");
  REQUIRE(too_deep);
  CHECK(too_deep->status == 400);
  CHECK(body(too_deep)["error"].get<std::string>().find("nested deeper than") != std::string::npos);
  json graph = json::parse(read(s.file()));
  auto unknown = post_run(c, s, {{"graph", graph}, {"set", {"src.nope=3"}}});
  REQUIRE(unknown);
  CHECK(unknown->status == 400);
  REQUIRE(body(unknown)["errors"].size() == 1);
  CHECK(body(unknown)["errors"][0]["node"] == "src");
  CHECK(body(unknown)["errors"][0]["message"].get<std::string>().rfind("unknown param 'nope' for source.test_pattern", 0) == 0);
  graph["nodes"][0]["params"]["width"] = 4;
  auto range = post_run(c, s, {{"graph", graph}});
  REQUIRE(range);
  CHECK(range->status == 400);
  CHECK(body(range)["errors"][0]["pointer"] == "/nodes/0/params/width");
  CHECK(body(range)["errors"][0]["line"].is_number());
  // Nothing ran.
  CHECK(c.Get("/api/preview/src/image")->status == 404);
  CHECK(!fs::exists(s.dir() / "graphs" / "out"));
}

TEST_CASE("serve: run with overrides, stats tick, queues fill, previews change, one run at a time, stop" * doctest::timeout(180)) {
  Served s("graphs/test_pattern.json");
  auto c = s.client();
  EventStream events(s);
  events.wait([](const auto& e) { return !e.empty(); });  // the stream's greeting: the state now
  CHECK(events.wait([](const auto&) { return true; })[0].data == json::parse(R"({"state": "idle", "run": 0})"));

  // count=-1: until stopped; width=96: the preview shows the override was applied.
  auto started = post_run(c, s, {{"graph", run_graph()}, {"set", {"src.count=-1", "src.width=96"}}});
  REQUIRE(started);
  CHECK(started->status == 202);
  auto again = post_run(c, s, {{"graph", run_graph()}});
  REQUIRE(again);
  CHECK(again->status == 409);

  // Stats while running, at most every 250 ms, with fired rising and the slow node's
  // input queue full (its source is not throttled).
  auto fired = [](const EventStream::Event& e) { return e.data["nodes"]["slow"]["fired"].get<std::int64_t>(); };
  auto seen = events.wait([&](const auto& e) {
    auto stats = named(e, "stats");
    return stats.size() >= 3 && fired(stats.back()) > fired(stats[stats.size() - 3]);
  });
  CHECK(named(seen, "state").back().data == json::parse(R"({"state": "running", "run": 1})"));
  json stats = named(seen, "stats").back().data;
  CHECK(stats["run"] == 1);
  for (const char* node : {"src", "slow", "colour", "bbox", "quiet", "end_slow", "end_bbox", "end_quiet"}) {
    CAPTURE(node);
    for (const char* key : {"fired", "dropped", "errors", "p50_ms", "p99_ms", "fps"}) CHECK(stats["nodes"][node][key].is_number());
  }
  CHECK(stats["nodes"]["quiet"]["fired"] == 0);
  CHECK(stats["nodes"]["slow"]["p50_ms"].get<double>() >= 19.0);  // it sleeps 20 ms a packet
  REQUIRE(stats["edges"].size() == 6);
  json slow_in;
  for (const json& e : stats["edges"])
    if (e["to"] == "slow.in") slow_in = e;
  REQUIRE(slow_in.is_object());
  CHECK(slow_in["from"] == "src.image");
  CHECK(slow_in["capacity"].get<int>() > 0);
  events.wait([](const auto& e) {
    for (const auto& st : named(e, "stats"))
      for (const json& edge : st.data["edges"])
        if (edge["to"] == "slow.in" && edge["fill"] == edge["capacity"]) return true;
    return false;
  });
  auto times = named(events.wait([](const auto&) { return true; }), "stats");
  for (std::size_t i = 1; i < times.size(); ++i) CHECK(times[i].data["elapsed_s"].get<double>() - times[i - 1].data["elapsed_s"].get<double>() >= 0.2);
  auto fps = [](const std::vector<EventStream::Event>& e) {
    auto stats = named(e, "stats");
    return stats.empty() ? 0.0 : stats.back().data["nodes"]["slow"]["fps"].get<double>();
  };
  CHECK(fps(events.wait([&](const auto& e) { return fps(e) > 0; })) < 60);  // 20 ms a packet: at most 50 a second

  // Previews: a JPEG of the newest frame, whose seq moves on; blobs as JSON; nothing yet
  // from a source nobody feeds; an output the run does not have.
  auto jpeg = c.Get("/api/preview/src/image");
  REQUIRE(jpeg);
  REQUIRE(jpeg->status == 200);
  CHECK(jpeg->get_header_value("Content-Type") == "image/jpeg");
  cv::Mat frame = cv::imdecode(std::vector<uchar>(jpeg->body.begin(), jpeg->body.end()), cv::IMREAD_COLOR);
  CHECK(frame.cols == 96);
  CHECK(frame.rows == 120);
  std::int64_t first = std::stoll(jpeg->get_header_value("X-MXR-Seq"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto later = c.Get("/api/preview/src/image");
  REQUIRE(later);
  CHECK(std::stoll(later->get_header_value("X-MXR-Seq")) > first);
  auto mask = c.Get("/api/preview/colour/mask");
  REQUIRE(mask);
  CHECK(mask->get_header_value("Content-Type") == "image/jpeg");
  auto blobs = c.Get("/api/preview/bbox/blobs");
  REQUIRE(blobs);
  CHECK(blobs->status == 200);
  CHECK(blobs->get_header_value("Content-Type").rfind("application/json", 0) == 0);
  CHECK(json::parse(blobs->body).is_array());
  CHECK(c.Get("/api/preview/quiet/out")->status == 204);
  auto unknown = c.Get("/api/preview/src/nope");
  REQUIRE(unknown);
  CHECK(unknown->status == 404);
  CHECK(body(unknown)["error"] == "the run has no output 'src.nope'");

  auto stop = c.Post("/api/stop", s.with_token(), "", "application/json");
  REQUIRE(stop);
  CHECK(stop->status == 200);
  auto ended = events.wait([](const auto& e) { return end_of(e, 1) && named(e, "state").back().data["state"] == "idle"; });
  const json& end = *end_of(ended, 1);
  CHECK(end["status"] == "ok");
  CHECK(end["exit"] == 0);
  CHECK(end["error"].is_null());
  CHECK(end["frames"].get<std::int64_t>() > 0);
  // The last packet stays viewable after the run.
  CHECK(c.Get("/api/preview/src/image")->status == 200);

  // The next run: a document that was never saved, capped at 5 frames, ends by itself.
  json small = json::parse(read(s.file()));
  auto five = post_run(c, s, {{"graph", small}, {"frames", 5}});
  REQUIRE(five);
  CHECK(five->status == 202);
  json end5 = *end_of(events.wait([](const auto& e) { return end_of(e, 2) != nullptr; }), 2);
  CHECK(end5["status"] == "ok");
  CHECK(end5["frames"] == 5);
  CHECK(fs::file_size(s.dir() / "graphs" / "out" / "test_pattern.avi") > 0);

  // A run whose node throws ends failed, saying which node and why.
  json failing = run_graph();
  failing["nodes"][1]["params"]["throw_at"] = 3;
  REQUIRE(post_run(c, s, {{"graph", failing}})->status == 202);
  json end3 = *end_of(events.wait([](const auto& e) { return end_of(e, 3) != nullptr; }), 3);
  CHECK(end3["status"] == "failed");
  CHECK(end3["exit"] == 1);
  CHECK(end3["error"].get<std::string>().find("slow") != std::string::npos);
}

TEST_CASE("serve: a graph-file node's outputs preview, and its edges' stats name its ports, as the graph does" * doctest::timeout(120)) {
  Served s("graphs/test_pattern.json");
  fs::create_directories(s.dir() / "graphs" / "parts");
  write(s.dir() / "graphs" / "parts" / "find.json", R"({"format": "mxr.graph", "version": 1,
    "inputs": {"image": {"to": "colour.image"}},
    "outputs": {"mask": {"from": "colour.mask"}, "blobs": {"from": "bbox.blobs"}},
    "nodes": [{"id": "colour", "type": "extract.colour"}, {"id": "bbox", "type": "body.bounding_box"}],
    "edges": [{"from": "colour.mask", "to": "bbox.mask"}]})");
  json graph = json::parse(R"({"format": "mxr.graph", "version": 1,
    "nodes": [
      {"id": "src", "type": "source.test_pattern", "params": {"pattern": "ball", "width": 160, "height": 120, "count": 8}},
      {"id": "find", "type": "graph:parts/find.json"},
      {"id": "end_blobs", "type": "sink.null"}, {"id": "end_mask", "type": "sink.null"}
    ],
    "edges": [{"from": "src.image", "to": "find.image"}, {"from": "find.blobs", "to": "end_blobs.in"},
              {"from": "find.mask", "to": "end_mask.in"}]})");
  auto c = s.client();
  EventStream events(s);
  REQUIRE(post_run(c, s, {{"graph", graph}})->status == 202);
  auto seen = events.wait([](const auto& e) { return end_of(e, 1) != nullptr; });
  CHECK((*end_of(seen, 1))["status"] == "ok");
  json stats = named(seen, "stats").back().data;  // the run's last
  CHECK(stats["nodes"]["find/colour"]["fired"] == 8);
  std::set<std::pair<std::string, std::string>> edges;
  for (const json& e : stats["edges"]) edges.insert({e["from"].get<std::string>(), e["to"].get<std::string>()});
  CHECK(edges.count({"src.image", "find.image"}));
  CHECK(edges.count({"find.blobs", "end_blobs.in"}));
  CHECK(edges.count({"find.mask", "end_mask.in"}));
  auto mask = c.Get("/api/preview/find/mask");
  REQUIRE(mask);
  CHECK(mask->status == 200);
  CHECK(mask->get_header_value("Content-Type") == "image/jpeg");
  auto blobs = c.Get("/api/preview/find/blobs");
  REQUIRE(blobs);
  CHECK(blobs->status == 200);
  CHECK(json::parse(blobs->body).is_array());
  CHECK(c.Get("/api/preview/find/colour")->status == 404);  // not a port it declares
}
