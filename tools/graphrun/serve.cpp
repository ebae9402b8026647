// graphrun serve: the editor and its API.
//
//   GET  /                    the editor (web/dist), this session's token in the page
//   GET  /api/session         {file, folder}
//   GET  /api/nodes           every node type's describe object; the port type hierarchy;
//                             `parts`: the graph files under the folder meant as nodes
//                             ("type": "graph:FILE"), described the same way
//   GET  /api/graph           the open graph file as it is on disk
//   GET  /api/files           {files: [...], truncated}: the files under the open file's
//                             folder, relative to it (input path params resolve there)
//   PUT  /api/graph[?file=F]  writes the body in the canonical layout to the open file, or
//                             to a new file F beside it (which then is the open file)
//   POST /api/validate        {"errors": [{pointer, node, line, col, message}], "parts":
//                             {...}}: the loader's own messages, all of them, at the line
//                             and column they would have in the saved file; and the node
//                             each graph:FILE type the body uses makes
//   POST /api/run             {graph, set: ["id.param=value"...], frames}: runs that
//                             document (saved or not) on the main thread; one run at a time
//   POST /api/stop            sources end their streams, the graph drains
//   GET  /api/events          Server-Sent Events: `state` {state, run}; while running,
//                             `stats` at most every 250 ms (per node fired, dropped,
//                             errors, p50 / p99 ms, fps; per edge queue fill); `end`
//                             {run, status, error, frames, wall_s}
//   GET  /api/preview/N/P     the newest packet on output N.P: JPEG or JSON, from a
//                             `latest` tap, so watching never slows the graph
//
// Nothing outside the open file's folder is read or written, but for the graph files a
// graph uses as nodes, read where the loader reads them when it runs the graph. The server listens on
// loopback unless --host asks otherwise. Every request but a GET needs the token it
// prints (X-MXR-Token); a request whose Origin is not this server's, or whose Host does not
// name it (DNS rebinding), is refused.
#include "tools/graphrun/serve.hpp"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <thread>

#include "runtime/graph.hpp"
#include "runtime/graph_format.hpp"
#include "runtime/json_pos.hpp"
#include "runtime/pipeline.hpp"
#include "tools/graphrun/serve_preview.hpp"

namespace mxr::serve {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTokenHeader = "X-MXR-Token";
constexpr std::size_t kMaxBody = 16 << 20;
constexpr auto kStatsPeriod = std::chrono::milliseconds(250);
constexpr auto kFpsWindow = std::chrono::seconds(1);
constexpr auto kPreviewPeriod = std::chrono::milliseconds(100);  // an output is encoded at most this often
constexpr auto kHeartbeat = std::chrono::seconds(1);             // finds closed event streams
constexpr int kFilesDepth = 3;           // /api/files: names at most this many folders down
constexpr std::size_t kMaxFiles = 2000;  // and at most this many of them
constexpr std::uintmax_t kMaxPartBytes = 1 << 20;  // larger .json files are not read for the palette
using Clock = std::chrono::steady_clock;

std::string random_token() {
  std::random_device rd;  // /dev/urandom
  std::string out;
  char hex[9];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(hex, sizeof hex, "%08x", static_cast<unsigned>(rd()));
    out += hex;
  }
  return out;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error("cannot read '" + p.string() + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Written beside the target and renamed over it, so a failed write never leaves half a file.
void write_file_atomically(const fs::path& target, const std::string& text) {
  fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".saving");
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) {
      std::error_code ignore;
      fs::remove(tmp, ignore);
      throw Error("cannot write '" + target.string() + "'");
    }
  }
  fs::rename(tmp, target);
}

// cpp-httplib compresses exactly "application/json", "application/javascript" and text/*
// with brotli at its highest quality whenever the browser accepts it: 40 s for the editor's
// 1.8 MB script on a busy 2-core machine, for a loopback connection. These spellings of the
// same types are sent as they are.
constexpr const char* kJson = "application/json; charset=utf-8";
constexpr const char* kJavaScript = "application/javascript; charset=utf-8";

void reply(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(), kJson);
}

void refuse(httplib::Response& res, int status, const std::string& message) {
  reply(res, status, {{"error", message}});
}

json problems_json(const std::vector<GraphProblem>& problems) {
  json errors = json::array();
  for (const GraphProblem& p : problems)
    errors.push_back({{"pointer", p.pointer},
                      {"node", p.node.empty() ? json() : json(p.node)},
                      {"line", p.line > 0 ? json(p.line) : json()},
                      {"col", p.col > 0 ? json(p.col) : json()},
                      {"message", p.message}});
  return errors;
}

bool is_wildcard(const std::string& host) { return host == "0.0.0.0" || host == "::" || host.empty(); }
bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}


// One run at a time. A run is loaded and tapped on an HTTP thread and runs on the main
// thread, where the graph's main-thread partition (GLFW / OpenGL) must run; stats,
// previews and stop() reach it from HTTP threads (Pipeline allows that).
class Runner {
 public:
  explicit Runner(const Registry& registry) : registry_(registry) {}

  // Throws GraphError for an invalid graph; false when a run is already going.
  bool start(const std::string& text, const std::string& file, const std::vector<std::string>& sets, std::int64_t frames) {
    {
      std::lock_guard lock(mutex_);
      if (state_ != "idle" || pending_) return false;
    }
    RunOptions options;
    options.max_frames = frames;
    auto pipeline = std::make_shared<Pipeline>(Pipeline::from_text(text, file, registry_, sets, options));
    auto run = std::make_shared<Run>();
    run->pipeline = pipeline;
    const Graph& g = pipeline->graph();
    for (std::size_t n = 0; n < g.nodes.size(); ++n)
      for (std::size_t o = 0; o < g.nodes[n].type->spec.outputs.size(); ++o) {
        std::string name = g.port_name({static_cast<int>(n), static_cast<int>(o)}, true);
        auto& view = run->previews[name];
        view.tap = pipeline->tap(name, {1, QueuePolicy::Latest});
        view.type = flowing_type(g, {static_cast<int>(n), static_cast<int>(o)});
      }
    // A node that uses a graph file shows its ports as the file declares them: the preview
    // of hand.spheres is hand/sphere.spheres', stats of an edge into hand.image are those of
    // the edges into the inner inputs it feeds.
    auto depth = [](const std::string& name) { return std::count(name.begin(), name.end(), '/'); };
    auto outermost = [&](std::map<std::string, std::string>& names, const std::string& inner, const std::string& outer) {
      auto [it, added] = names.emplace(inner, outer);
      if (!added && depth(outer) < depth(it->second)) it->second = outer;
    };
    for (const auto& [name, e] : g.part_outputs) {
      std::string inner = g.port_name(e, true);
      run->aliases[name] = inner;
      outermost(run->outer_outputs, inner, name);
    }
    for (const auto& [name, ends] : g.part_inputs)
      for (Endpoint e : ends) outermost(run->outer_inputs, g.port_name(e, false), name);
    std::lock_guard lock(mutex_);
    if (state_ != "idle" || pending_) return false;
    run->id = ++runs_;
    pending_ = run;
    changed_.notify_all();
    return true;
  }

  void stop() {
    std::lock_guard lock(mutex_);
    if (current_ && state_ == "running") {
      state_ = "stopping";
      publish_locked("state", state_json_locked());
      current_->pipeline->stop();
    }
  }

  // The main thread: runs what start() hands over until shutdown().
  void serve_runs() {
    while (true) {
      std::shared_ptr<Run> run;
      {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return pending_ || shutdown_; });
        if (shutdown_) return;
        run = std::move(pending_);
        current_ = run;
        state_ = "running";
        started_ = Clock::now();
        fps_window_.clear();
        publish_locked("state", state_json_locked());
      }
      std::string error;
      try {
        run->pipeline->run();
      } catch (const std::exception& e) {
        error = e.what();
      }
      RunStats stats = run->pipeline->stats();
      std::lock_guard lock(mutex_);
      state_ = "idle";
      publish_locked("stats", stats_json_locked(stats));
      publish_locked("end", {{"run", run->id},
                             {"status", error.empty() ? "ok" : "failed"},
                             {"exit", error.empty() ? 0 : 1},
                             {"error", error.empty() ? json() : json(error)},
                             {"frames", stats.frames},
                             {"wall_s", stats.wall_s}});
      publish_locked("state", state_json_locked());
    }
  }

  void shutdown() {
    std::lock_guard lock(mutex_);
    shutdown_ = true;
    if (current_ && state_ != "idle") current_->pipeline->stop();
    changed_.notify_all();
  }

  struct Event {
    std::uint64_t id;
    std::string name;
    json data;
  };

  // Events after `cursor`; while running, a fresh `stats` event at most every kStatsPeriod.
  // Waits up to `timeout` for something to say; empty on timeout or shutdown.
  std::vector<Event> next_events(std::uint64_t& cursor, Clock::time_point& last_stats, Clock::duration timeout) {
    std::unique_lock lock(mutex_);
    auto until = Clock::now() + timeout;
    while (true) {
      std::vector<Event> out;
      for (const Event& e : events_)
        if (e.id > cursor) out.push_back(e);
      if (!out.empty()) cursor = out.back().id;
      if (state_ != "idle" && Clock::now() - last_stats >= kStatsPeriod) {
        last_stats = Clock::now();
        out.push_back({0, "stats", live_stats_locked()});
      }
      if (!out.empty() || shutdown_) return out;
      auto wake = state_ != "idle" ? std::min(until, last_stats + kStatsPeriod) : until;
      if (changed_.wait_until(lock, wake) == std::cv_status::timeout && Clock::now() >= until) return {};
    }
  }

  json state_json() {
    std::lock_guard lock(mutex_);
    return state_json_locked();
  }
  std::uint64_t last_event() {
    std::lock_guard lock(mutex_);
    return events_.empty() ? 0 : events_.back().id;
  }
  bool shutting_down() {
    std::lock_guard lock(mutex_);
    return shutdown_;
  }

  enum class Preview { Ok, NoRun, NoPort, NoPacket };
  // The newest packet of output `port` ("node.port") of the current or last run.
  Preview preview(const std::string& port, PreviewBody& body, std::int64_t& seq) {
    std::shared_ptr<Run> run;
    {
      std::lock_guard lock(mutex_);
      run = current_;
    }
    if (!run) return Preview::NoRun;
    auto alias = run->aliases.find(port);
    auto it = run->previews.find(alias == run->aliases.end() ? port : alias->second);
    if (it == run->previews.end()) return Preview::NoPort;
    View& view = it->second;
    std::lock_guard lock(view.mutex);
    Packet p;
    while (view.tap->next(p, std::chrono::nanoseconds(0)) == Tap::Status::Ok) view.newest = p;
    if (view.newest.empty()) return Preview::NoPacket;
    bool stale = view.encoded_seq != view.newest.seq() && Clock::now() - view.encoded_at >= kPreviewPeriod;
    if (view.encoded_seq == kNothingEncoded || stale) {
      view.body = preview_body(view.newest, registry_.port_types().find(view.type));
      view.encoded_seq = view.newest.seq();
      view.encoded_at = Clock::now();
    }
    body = view.body;
    seq = view.encoded_seq;
    return Preview::Ok;
  }

 private:
  static constexpr std::int64_t kNothingEncoded = std::numeric_limits<std::int64_t>::min();
  struct View {
    std::shared_ptr<Tap> tap;
    std::string type;
    std::mutex mutex;
    Packet newest;
    PreviewBody body;
    std::int64_t encoded_seq = kNothingEncoded;
    Clock::time_point encoded_at{};
  };
  struct Run {
    std::uint64_t id = 0;
    std::shared_ptr<Pipeline> pipeline;
    std::map<std::string, View> previews;  // "node.port" -> its tap; built before the run
    // Graph-file nodes' ports: "hand.spheres" -> "hand/sphere.spheres", and back, the
    // outermost name of an inner port ("hand/sphere.disparity" -> "hand.disparity").
    std::map<std::string, std::string> aliases, outer_outputs, outer_inputs;
  };

  // The type an output carries as the loader resolved it: an `any` output has its edges'.
  static std::string flowing_type(const Graph& g, Endpoint out) {
    for (const EdgeSpec& e : g.edges)
      if (e.from.node == out.node && e.from.port == out.port) return e.type;
    return g.output_type(out);
  }

  json state_json_locked() const { return {{"state", state_}, {"run", runs_}}; }

  void publish_locked(const std::string& name, json data) {
    events_.push_back({++event_ids_, name, std::move(data)});
    while (events_.size() > 64) events_.pop_front();
    changed_.notify_all();
  }

  json stats_json_locked(const RunStats& stats) {
    double elapsed = std::chrono::duration<double>(Clock::now() - started_).count();
    // fps over the last second: the oldest sample in the window against now.
    auto now = Clock::now();
    std::map<std::string, std::int64_t> fired;
    for (const NodeStats& n : stats.nodes) fired[n.id] = n.fired;
    fps_window_.push_back({now, fired});
    while (fps_window_.size() > 2 && now - fps_window_[1].first >= kFpsWindow) fps_window_.pop_front();
    const auto& [then, fired_then] = fps_window_.front();
    double dt = std::chrono::duration<double>(now - then).count();
    json nodes = json::object();
    for (const NodeStats& n : stats.nodes) {
      auto before = fired_then.find(n.id);
      double fps = dt > 0.05 && before != fired_then.end() ? (n.fired - before->second) / dt : 0;
      nodes[n.id] = {{"fired", n.fired},
                     {"dropped", n.dropped},
                     {"errors", n.errors},
                     {"p50_ms", n.process.percentile_ms(0.5)},
                     {"p99_ms", n.process.percentile_ms(0.99)},
                     {"fps", fps}};
    }
    json edges = json::array();
    auto named = [](const std::map<std::string, std::string>& outer, const std::string& port) {
      auto it = outer.find(port);
      return it == outer.end() ? port : it->second;
    };
    for (const EdgeStats& e : stats.edges)
      edges.push_back({{"from", named(current_->outer_outputs, e.from)}, {"to", named(current_->outer_inputs, e.to)},
                       {"fill", e.queued}, {"capacity", e.capacity}, {"high_water", e.high_water}, {"dropped", e.dropped}});
    return {{"run", runs_}, {"elapsed_s", elapsed}, {"frames", stats.frames}, {"nodes", nodes}, {"edges", edges}};
  }

  // Shared by every event stream: one snapshot per half period at most.
  json live_stats_locked() {
    if (Clock::now() - live_at_ >= kStatsPeriod / 2 || live_.is_null() || live_["run"] != runs_) {
      live_ = stats_json_locked(current_->pipeline->stats());
      live_at_ = Clock::now();
    }
    return live_;
  }

  const Registry& registry_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::string state_ = "idle";  // idle, running, stopping
  std::uint64_t runs_ = 0, event_ids_ = 0;
  std::shared_ptr<Run> pending_, current_;  // current_: the running or last run
  std::deque<Event> events_;
  json live_;
  Clock::time_point started_{}, live_at_{};
  std::deque<std::pair<Clock::time_point, std::map<std::string, std::int64_t>>> fps_window_;
  bool shutdown_ = false;
};

class Server {
 public:
  Server(const Options& o, const Registry& registry)
      : options_(o), registry_(registry), token_(random_token()), runner_(registry) {}

  int run(const std::atomic<int>& interrupts) {
    // Counted from here: a signal sent as soon as the address is printed (before the
    // watcher below starts) still stops the server.
    const int interrupted_at_start = interrupts.load();
    if (!open_graph()) return 2;
    routes();
    int port = options_.port;
    bool bound = port == 0 ? (port = http_.bind_to_any_port(options_.host)) > 0 : http_.bind_to_port(options_.host, port);
    if (!bound) {
      std::fprintf(stderr, "graphrun: serve: cannot listen on %s:%d\n", options_.host.c_str(), options_.port);
      return 2;
    }
    port_ = port;
    std::string shown = options_.host.find(':') != std::string::npos ? "[" + options_.host + "]" : options_.host;
    if (!is_loopback(options_.host))
      std::fprintf(stderr, "graphrun: serve: warning: listening on %s, not loopback: anyone who can reach it can read the graph's folder\n",
                   options_.host.c_str());
    std::fprintf(stderr, "graphrun: editing %s at http://%s:%d/\n", file_.empty() ? "a new graph" : file_.string().c_str(),
                 shown.c_str(), port);
    std::fprintf(stderr, "graphrun: token for scripts (%s header): %s\n", kTokenHeader, token_.c_str());
    if (!fs::exists(fs::path(options_.web_dir) / "index.html"))
      std::fprintf(stderr, "graphrun: serve: no front end in %s (scripts/setup.sh builds it); the API works\n",
                   options_.web_dir.c_str());
    std::atomic<bool> listened{false};
    std::thread listener([&] {
      http_.listen_after_bind();
      listened = true;
    });
    // cpp-httplib's stop() does nothing before the listener runs: wait until it does.
    while (!http_.is_running() && !listened) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::thread watcher([&] {
      while (interrupts.load() == interrupted_at_start) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      std::fputs("graphrun: serve: stopping\n", stderr);
      runner_.shutdown();
    });
    runner_.serve_runs();  // the main thread runs the graphs
    http_.stop();
    listener.join();
    watcher.join();
    return 0;
  }

 private:
  // The folder is the opened file's (its real one, through symlinks), or the current one.
  bool open_graph() {
    std::error_code ec;
    if (options_.graph.empty()) {
      folder_ = fs::current_path();
      return true;
    }
    fs::path p = fs::weakly_canonical(fs::absolute(options_.graph), ec);
    if (ec || !fs::is_regular_file(p)) {
      std::fprintf(stderr, "graphrun: serve: %s: cannot open graph file\n", options_.graph.c_str());
      return false;
    }
    file_ = p;
    folder_ = p.parent_path();
    return true;
  }

  // Host names that reach this server: a browser sends one of them in Host and, as
  // scheme://host, in Origin.
  bool host_allowed(const std::string& host) const {
    if (is_wildcard(options_.host)) return true;
    std::string port = ":" + std::to_string(port_);
    if (host == options_.host + port || host == "[" + options_.host + "]" + port) return true;
    return is_loopback(options_.host) &&
           (host == "127.0.0.1" + port || host == "localhost" + port || host == "[::1]" + port);
  }

  // Refuses what a page from elsewhere could send; the token guards every change.
  httplib::Server::HandlerResponse guard(const httplib::Request& req, httplib::Response& res) const {
    std::string host = req.get_header_value("Host");
    if (!host_allowed(host)) {
      refuse(res, 403, "Host '" + host + "' does not name this server");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Origin") && req.get_header_value("Origin") != "http://" + host) {
      refuse(res, 403, "requests from " + req.get_header_value("Origin") + " are refused");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.method != "GET" && req.method != "HEAD" && req.get_header_value(kTokenHeader) != token_) {
      refuse(res, 401, std::string("this request needs the session's token in ") + kTokenHeader);
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  void routes() {
    http_.set_payload_max_length(kMaxBody);
    // Short, so that stopping never waits long on a browser's idle keep-alive connection.
    http_.set_keep_alive_timeout(1);
    http_.set_pre_routing_handler([this](const auto& req, auto& res) { return guard(req, res); });
    http_.Get("/", [this](const auto&, auto& res) { index(res); });
    http_.Get(R"(/assets/([A-Za-z0-9_.-]+))", [this](const auto& req, auto& res) { asset(req.matches[1], res); });
    http_.Get("/api/session", [this](const auto&, auto& res) { reply(res, 200, session()); });
    http_.Get("/api/nodes", [this](const auto&, auto& res) { reply(res, 200, nodes()); });
    http_.Get("/api/graph", [this](const auto&, auto& res) { get_graph(res); });
    http_.Get("/api/files", [this](const auto&, auto& res) { reply(res, 200, files()); });
    http_.Put("/api/graph", [this](const auto& req, auto& res) { put_graph(req, res); });
    http_.Post("/api/validate", [this](const auto& req, auto& res) { reply(res, 200, validate(req.body)); });
    http_.Post("/api/run", [this](const auto& req, auto& res) { run(req, res); });
    http_.Post("/api/stop", [this](const auto&, auto& res) {
      runner_.stop();
      reply(res, 200, runner_.state_json());
    });
    http_.Get("/api/events", [this](const auto&, auto& res) { events(res); });
    http_.Get(R"(/api/preview/([^/]+)/([^/]+))", [this](const auto& req, auto& res) { preview(req, res); });

    http_.set_exception_handler([](const auto&, auto& res, std::exception_ptr ep) {
      std::string what = "internal error";
      try {
        std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      refuse(res, 500, what);
    });
  }

  void index(httplib::Response& res) const {
    fs::path page = fs::path(options_.web_dir) / "index.html";
    if (!fs::exists(page)) {
      res.set_content("<!doctype html><title>mxr editor</title><p>The editor's front end is not built: run "
                      "<code>scripts/setup.sh</code> (it needs node and npm), then reload.",
                      "text/html");
      return;
    }
    std::string html = read_file(page);
    if (auto at = html.find("__MXR_TOKEN__"); at != std::string::npos) html.replace(at, 13, token_);
    res.set_header("Cache-Control", "no-store");
    res.set_content(html, "text/html");
  }

  // The front end's build output: web/dist/assets/NAME, NAME without a '/'.
  void asset(const std::string& name, httplib::Response& res) const {
    fs::path p = fs::path(options_.web_dir) / "assets" / name;
    if (name.find("..") != std::string::npos || !fs::is_regular_file(p)) return refuse(res, 404, "no asset '" + name + "'");
    std::string ext = p.extension().string();
    const char* type = ext == ".js" ? kJavaScript : ext == ".css" ? "text/css" : ext == ".svg" ? "image/svg+xml" : "application/octet-stream";
    res.set_header("Cache-Control", "max-age=31536000, immutable");  // Vite names them by content hash
    res.set_content(read_file(p), type);
  }

  json session() const {
    std::lock_guard lock(mutex_);
    return {{"file", file_.empty() ? json() : json(file_.filename().string())}, {"folder", folder_.string()}};
  }

  json nodes() const {
    json types = json::array(), port_types = json::array();
    for (const NodeType* t : registry_.all()) {
      json d = t->spec.describe();
      // Which type an output typed by a param has for each value: the editor checks
      // connections with it.
      for (std::size_t i = 0; i < t->spec.outputs.size(); ++i)
        if (!t->spec.outputs[i].type_param.empty()) d["outputs"][i]["type_by_value"] = t->spec.outputs[i].type_by_value;
      types.push_back(d);
    }
    for (const PortType* t : registry_.port_types().all())
      port_types.push_back({{"name", t->name}, {"doc", t->doc}, {"parent", t->parent.empty() ? json() : json(t->parent)}});
    return {{"types", types}, {"port_types", port_types}, {"any", kAnyType}, {"parts", parts()}};
  }

  // The node a graph file makes for `type` ("graph:FILE", FILE relative to `base`, as the
  // loader resolves it), described as a C++ node is; where the file makes none, the
  // loader's messages in `error` and no ports, so the editor shows why on the node.
  json describe_part(const std::string& type, const fs::path& base) const {
    const std::string file = type.substr(std::strlen(kGraphTypePrefix));
    try {
      NodeSpec spec = load_graph_part(resolve_input_path(file, base.string()), registry_);
      spec.type = type;
      return spec.describe();
    } catch (const Error& e) {
      std::string why;
      if (const auto* g = dynamic_cast<const GraphError*>(&e))
        for (const std::string& m : g->messages()) why += (why.empty() ? "" : "\n") + m;
      else
        why = e.what();
      return {{"type", type}, {"doc", ""}, {"inputs", json::array()}, {"outputs", json::array()},
              {"params", json::array()}, {"error", why}};
    }
  }

  // The palette's "graphs": files under the folder that are graphs meant as nodes (they
  // declare inputs, outputs or params), by their type relative to the folder.
  json parts() const {
    fs::path folder;
    {
      std::lock_guard lock(mutex_);
      folder = folder_;
    }
    json out = json::array();
    for (const std::string& name : folder_files(folder).first) {
      std::error_code ec;
      fs::path p = folder / name;
      if (p.extension() != ".json" || fs::file_size(p, ec) > kMaxPartBytes || ec) continue;
      std::ifstream in(p, std::ios::binary);
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      JsonSyntaxError not_json;
      std::optional<json> doc = parse_json(text, not_json);
      if (!in || !doc || !is_graph_part(*doc) || doc->value("format", json()) != "mxr.graph") continue;
      out.push_back(describe_part(kGraphTypePrefix + name, folder));
    }
    return out;
  }

  void get_graph(httplib::Response& res) const {
    std::lock_guard lock(mutex_);
    if (file_.empty()) return refuse(res, 404, "no graph file is open: PUT /api/graph?file=NAME.json saves a new one");
    res.set_header("Cache-Control", "no-store");
    res.set_content(read_file(file_), kJson);
  }

  // What an input path param may name, for the editor's path fields.
  json files() const {
    fs::path folder;
    {
      std::lock_guard lock(mutex_);
      folder = folder_;
    }
    auto [names, truncated] = folder_files(folder);
    return {{"files", names}, {"truncated", truncated}};
  }

  // Regular files under `folder`, relative to it and sorted, hidden ones and hidden folders
  // left out, symlinked folders not followed; and whether there were more than kMaxFiles.
  static std::pair<std::vector<std::string>, bool> folder_files(const fs::path& folder) {
    std::vector<std::string> names;
    bool truncated = false;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec), end; !ec && it != end;
         it.increment(ec)) {
      bool hidden = it->path().filename().string().front() == '.';
      if (it->is_directory(ec)) {
        if (hidden || it.depth() + 1 >= kFilesDepth) it.disable_recursion_pending();
        continue;
      }
      if (hidden || !it->is_regular_file(ec)) continue;
      if (names.size() == kMaxFiles) {
        truncated = true;
        break;
      }
      names.push_back(it->path().lexically_relative(folder).generic_string());
    }
    std::sort(names.begin(), names.end());
    return {std::move(names), truncated};
  }

  // "name.json" in the open file's folder: no other folder, no hidden file.
  std::optional<fs::path> new_file(const std::string& name, std::string& why) const {
    if (name.empty() || name.find('/') != std::string::npos || name.find('\\') != std::string::npos ||
        name[0] == '.' || name.size() < 6 || name.substr(name.size() - 5) != ".json") {
      why = "file '" + name + "': a graph is saved as NAME.json in " + folder_.string() + ", nothing else";
      return std::nullopt;
    }
    return folder_ / name;
  }

  void put_graph(const httplib::Request& req, httplib::Response& res) {
    std::lock_guard lock(mutex_);
    fs::path target = file_;
    if (req.has_param("file")) {
      std::string why;
      auto p = new_file(req.get_param_value("file"), why);
      if (!p) return refuse(res, 403, why);
      if (*p != file_ && fs::exists(*p))
        return refuse(res, 409, p->filename().string() + " exists: only the open file or a new file is written");
      target = *p;
    }
    if (target.empty()) return refuse(res, 400, "no graph file is open: give ?file=NAME.json");
    std::string text;
    try {
      text = format_graph_text(req.body, target.filename().string());
    } catch (const GraphError& e) {
      return reply(res, 400, {{"error", e.messages().front()}, {"errors", problems_json(e.problems())}});
    }
    write_file_atomically(target, text);
    file_ = target;
    reply(res, 200, {{"file", file_.filename().string()}, {"bytes", text.size()}});
  }

  // The loader's name for the graph: the open file, so that relative paths resolve as
  // they do when the file runs.
  std::string graph_name() const {
    std::lock_guard lock(mutex_);
    return (file_.empty() ? folder_ / "untitled.json" : file_).string();
  }

  json validate(const std::string& body) const {
    std::string name = graph_name();
    json errors = json::array();
    try {
      load_graph_text(format_graph_text(body, name), name, registry_);
    } catch (const GraphError& e) {
      errors = problems_json(e.problems());
    }
    // The nodes its graph:FILE types make, for the editor to draw them with their ports.
    json parts = json::object();
    JsonSyntaxError not_json;
    std::optional<json> doc = parse_json(body, not_json);
    if (doc && doc->is_object() && doc->contains("nodes") && (*doc)["nodes"].is_array())
      for (const json& n : (*doc)["nodes"]) {
        if (!n.is_object() || !n.contains("type") || !n["type"].is_string()) continue;
        std::string type = n["type"];
        if (is_graph_type(type) && !parts.contains(type) && parts.size() < kMaxGraphIncludes)
          parts[type] = describe_part(type, fs::path(name).parent_path());
      }
    return {{"errors", errors}, {"parts", parts}};
  }

  // {graph: {...}, set: [...], frames: N}
  void run(const httplib::Request& req, httplib::Response& res) {
    // parse_json, never json::parse: its nesting limit keeps a deep body from blowing the
    // stack in the formatter and the copies below.
    JsonSyntaxError syntax;
    std::optional<json> parsed = parse_json(req.body, syntax);
    if (!parsed) return refuse(res, 400, "the body is not JSON: " + syntax.message);
    json& body = *parsed;
    if (!body.is_object() || !body.contains("graph"))
      return refuse(res, 400, "expected {\"graph\": {...}, \"set\": [\"id.param=value\"...], \"frames\": N}");
    std::vector<std::string> sets;
    if (body.contains("set")) {
      if (!body["set"].is_array()) return refuse(res, 400, "'set' is a list of \"id.param=value\" strings");
      for (const json& s : body["set"]) {
        if (!s.is_string()) return refuse(res, 400, "'set' is a list of \"id.param=value\" strings");
        sets.push_back(s.get<std::string>());
      }
    }
    std::int64_t frames = -1;
    if (body.contains("frames")) {
      if (!body["frames"].is_number_integer() || body["frames"].get<std::int64_t>() < 0)
        return refuse(res, 400, "'frames' is a count >= 0");
      frames = body["frames"].get<std::int64_t>();
    }
    std::string name = graph_name();
    try {
      if (!runner_.start(format_graph(body["graph"]), name, sets, frames))
        return refuse(res, 409, "a run is going: stop it first (one run at a time)");
    } catch (const GraphError& e) {
      return reply(res, 400, {{"error", "the graph has problems"}, {"errors", problems_json(e.problems())}});
    } catch (const Error& e) {
      return refuse(res, 400, e.what());
    }
    reply(res, 202, {{"state", "starting"}});
  }

  void events(httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    auto cursor = std::make_shared<std::uint64_t>(runner_.last_event());
    auto greeted = std::make_shared<bool>(false);
    auto last_stats = std::make_shared<Clock::time_point>();
    res.set_chunked_content_provider("text/event-stream", [this, cursor, greeted, last_stats](std::size_t, httplib::DataSink& sink) {
      auto send = [&](const std::string& name, const json& data) {
        std::string frame = "event: " + name + "\ndata: " + data.dump() + "\n\n";
        return sink.write(frame.data(), frame.size());
      };
      if (!*greeted) {
        *greeted = true;
        return send("state", runner_.state_json());
      }
      auto events = runner_.next_events(*cursor, *last_stats, kHeartbeat);
      if (runner_.shutting_down()) {
        sink.done();
        return true;
      }
      if (events.empty()) return sink.write(": \n\n", 4);  // a comment: finds closed streams
      for (const auto& e : events)
        if (!send(e.name, e.data)) return false;
      return true;
    });
  }

  void preview(const httplib::Request& req, httplib::Response& res) {
    std::string port = req.matches[1].str() + "." + req.matches[2].str();
    PreviewBody body;
    std::int64_t seq = 0;
    switch (runner_.preview(port, body, seq)) {
      case Runner::Preview::NoRun: return refuse(res, 404, "nothing has run yet");
      case Runner::Preview::NoPort: return refuse(res, 404, "the run has no output '" + port + "'");
      case Runner::Preview::NoPacket: res.status = 204; return;
      case Runner::Preview::Ok: break;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-MXR-Seq", std::to_string(seq));
    res.set_content(body.bytes, body.content_type.c_str());
  }

  Options options_;
  const Registry& registry_;
  const std::string token_;
  Runner runner_;
  httplib::Server http_;
  int port_ = 0;
  mutable std::mutex mutex_;
  fs::path folder_, file_;  // under mutex_ (file_ changes when a new file is saved)
};

}  // namespace

int serve(const Options& options, const Registry& registry, const std::atomic<int>& interrupts) {
  return Server(options, registry).run(interrupts);
}

}  // namespace mxr::serve
