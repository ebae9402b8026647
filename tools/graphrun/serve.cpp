// graphrun serve: the editor and its API.
//
//   GET  /                    the editor (web/dist), this session's token in the page
//   GET  /api/session         {file, folder, runs}
//   GET  /api/nodes           every node type's describe object; the port type hierarchy
//   GET  /api/graph           the open graph file as it is on disk
//   PUT  /api/graph[?file=F]  writes the body in the canonical layout to the open file, or
//                             to a new file F beside it (which then is the open file)
//   POST /api/validate        {"errors": [{pointer, node, line, col, message}]}: the
//                             loader's own messages, all of them, at the line and column
//                             they would have in the saved file
//
// Nothing outside the open file's folder is read or written. The server listens on
// loopback unless --host asks otherwise. Every request but a GET needs the token it
// prints (X-MXR-Token); a request whose Origin is not this server's, or whose Host does not
// name it (DNS rebinding), is refused.
#include "tools/graphrun/serve.hpp"

#include <httplib.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "runtime/graph.hpp"
#include "runtime/graph_format.hpp"

namespace mxr::serve {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTokenHeader = "X-MXR-Token";
constexpr std::size_t kMaxBody = 16 << 20;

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


class Server {
 public:
  Server(const Options& o, const Registry& registry)
      : options_(o), registry_(registry), token_(random_token()) {}

  int run(const std::atomic<int>& interrupts) {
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
    std::thread listener([this] { http_.listen_after_bind(); });
    for (int seen = interrupts.load(); interrupts.load() == seen;)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::fputs("graphrun: serve: stopping\n", stderr);
    http_.stop();
    listener.join();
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
    http_.Put("/api/graph", [this](const auto& req, auto& res) { put_graph(req, res); });
    http_.Post("/api/validate", [this](const auto& req, auto& res) { reply(res, 200, validate(req.body)); });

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
    // runs: whether this server runs graphs (the run API comes with runtime/pipeline.hpp).
    return {{"file", file_.empty() ? json() : json(file_.filename().string())}, {"folder", folder_.string()}, {"runs", false}};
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
    return {{"types", types}, {"port_types", port_types}, {"any", kAnyType}};
  }

  void get_graph(httplib::Response& res) const {
    std::lock_guard lock(mutex_);
    if (file_.empty()) return refuse(res, 404, "no graph file is open: PUT /api/graph?file=NAME.json saves a new one");
    res.set_header("Cache-Control", "no-store");
    res.set_content(read_file(file_), kJson);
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
    try {
      load_graph_text(format_graph_text(body, name), name, registry_);
    } catch (const GraphError& e) {
      return {{"errors", problems_json(e.problems())}};
    }
    return {{"errors", json::array()}};
  }


  Options options_;
  const Registry& registry_;
  const std::string token_;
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
