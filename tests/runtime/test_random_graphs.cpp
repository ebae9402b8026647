// The scheduler on random graphs: sources of random length and pace, fan-out, joins of
// 2-4 inputs, Latest inputs, util.delay closing cycles, 1-3 pool partitions and the main
// thread, random capacities and policies, nodes of random cost, some that throw (most
// with on_error: skip), util.fault. Each run is checked against the scheduler's promises:
//   - it ends (a time limit per graph), and a stop() ends an endless one;
//   - every node opens and closes exactly once, and never fires twice at once;
//   - seqs increase along every edge; a join's inputs share its seq;
//   - per edge, pushed = delivered + dropped + queued, nothing queued at the end;
//     a node's dropped is the sum of its input edges';
//   - deterministic graphs (block edges, unpaced, nothing fails or filters, no Latest
//     inputs) deliver exactly the frames every input has, and drop nothing when all
//     sources are equally long.
// A failure prints the seed and the graph (also written to the temp folder); rerun one
// with MXR_RANDOM_SEED=<seed>, more with MXR_RANDOM_GRAPHS=<count>, others with
// MXR_RANDOM_BASE=<n>.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "runtime/pipeline.hpp"
#include "tests/runtime/graph_helpers.hpp"

using namespace mxr;
using namespace mxr::testing;
using namespace std::chrono_literals;

namespace {

#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr int kDefaultGraphs = 300;  // sanitizers run 5-15x slower
#else
constexpr int kDefaultGraphs = 2000;
#endif

struct RandomGraph {
  json doc;
  bool deterministic = false;    // the exact frame sets can be computed
  bool equal_sources = false;    // ... and every source is as long as the others
  bool endless = false;          // a source never ends: the test stops the run
  std::string fails_at;          // a node without on_error: skip that will throw ("" if none)
  // Deterministic graphs: the seqs each node can fire for (its inputs all have them), and
  // those it must fire for (a consumer needs them). A node whose every consumer has closed
  // is closed too, so between the two is timing.
  std::map<std::string, std::set<std::int64_t>> expected, needed;
};

class Generator {
 public:
  explicit Generator(std::uint64_t seed) : rng_(seed), seed_(seed) {}

  RandomGraph make() {
    RandomGraph g;
    int pools = pick(1, 3);
    json partitions = json::object();
    for (int p = 0; p < pools; ++p) partitions["p" + std::to_string(p)] = {{"threads", pick(1, 2)}};
    bool main_thread = chance(0.25);
    if (main_thread) partitions["main"] = {{"main_thread", true}};
    auto partition = [&] {
      int n = pick(0, pools - (main_thread ? 0 : 1));
      return n == pools ? std::string("main") : "p" + std::to_string(n);
    };

    g.deterministic = chance(0.3);
    const bool det = g.deterministic;
    json nodes = json::array(), edges = json::array();
    std::vector<std::string> producers;  // node ids with an `out` port, in order
    std::vector<std::string> order;      // every node id, producers before consumers
    std::map<std::string, std::vector<std::string>> consumers;
    auto edge = [&](const std::string& from, const std::string& to) {
      json e = {{"from", from + ".out"}, {"to", to}};
      consumers[from].push_back(to.substr(0, to.find('.')));
      if (!det) {
        double r = uniform();
        json q = json::object();
        if (r < 0.2) q["policy"] = "drop_oldest";
        else if (r < 0.4) q["policy"] = "latest";
        if (q.value("policy", "") != "latest" && chance(0.7)) q["capacity"] = pick(1, 4);
        if (!q.empty()) e["queue"] = q;
      } else if (chance(0.7)) {
        e["queue"] = {{"capacity", pick(1, 4)}};
      }
      edges.push_back(e);
    };

    int sources = pick(1, 3);
    std::int64_t common_count = pick(0, 40);
    g.equal_sources = det && chance(0.5);
    for (int i = 0; i < sources; ++i) {
      std::string id = "s" + std::to_string(i);
      std::int64_t count = g.equal_sources ? common_count : pick(0, 40);
      double fps = 0;
      if (!det && chance(0.2)) {
        fps = pick(2000, 10000);
        count = std::min<std::int64_t>(count, 20);
      }
      if (!det && chance(0.03)) {
        count = -1;
        g.endless = true;
      }
      nodes.push_back({{"id", id}, {"type", "test.probe_source"}, {"partition", partition()},
                       {"params", {{"count", count}, {"fps", fps}}}});
      producers.push_back(id);
      order.push_back(id);
      auto& frames = g.expected[id];  // also when empty: every probe has its entry
      for (std::int64_t s = 0; s < count; ++s) frames.insert(s);
    }

    int middles = pick(0, 8);
    std::vector<std::string> open_latest;  // probes whose Latest input may close a cycle
    for (int i = 0; i < middles; ++i) {
      std::string id = "m" + std::to_string(i);
      double kind = uniform();
      const std::string& a = producers[pick(0, static_cast<int>(producers.size()) - 1)];
      if (!det && kind < 0.15) {
        // util.fault: slow, or failing with skip (or, rarely, failing for real)
        json params = {{"seed", pick(0, 1 << 20)}};
        json node = {{"id", id}, {"type", "util.fault"}, {"partition", partition()}};
        double f = uniform();
        if (f < 0.3) params["sleep_us"] = pick(10, 200);
        else if (f < 0.6) params["throw_p"] = 0.2;
        else if (f < 0.9) params["throw_at"] = pick(0, 20);
        else params["busy_us"] = pick(10, 100);
        bool throws = params.contains("throw_p") || params.contains("throw_at");
        if (throws && (chance(0.9) || !g.fails_at.empty())) node["on_error"] = "skip";
        else if (throws) g.fails_at = id;
        node["params"] = params;
        nodes.push_back(node);
        edge(a, id + ".in");
      } else if (!det && kind < 0.22) {
        nodes.push_back({{"id", id}, {"type", "util.delay"}, {"partition", partition()},
                         {"params", {{"frames", pick(1, 3)}}}});
        edge(a, id + ".in");
      } else {
        int seq_count = pick(1, 10) <= 6 ? 1 : pick(2, 4);
        json params = {{"seed", pick(0, 1 << 20)}};
        if (chance(0.1)) params["cost_us"] = pick(5, 100);
        json node = {{"id", id}, {"type", "test.probe"}, {"partition", partition()}};
        if (!det && chance(0.1)) {
          params["throw_p"] = 0.1;
          node["on_error"] = "skip";
        }
        node["params"] = params;
        nodes.push_back(node);
        const char* ports[] = {"a", "b", "c", "d"};
        std::set<std::int64_t> fires = g.expected[a];
        edge(a, id + ".a");
        for (int k = 1; k < seq_count; ++k) {
          const std::string& from = producers[pick(0, static_cast<int>(producers.size()) - 1)];
          edge(from, id + "." + ports[k]);
          std::set<std::int64_t> both;
          for (auto s : fires)
            if (g.expected[from].count(s)) both.insert(s);
          fires = both;
        }
        g.expected[id] = fires;
        if (!det && chance(0.2)) {
          if (chance(0.5)) open_latest.push_back(id);
          else edge(producers[pick(0, static_cast<int>(producers.size()) - 1)], id + ".l");
        }
      }
      producers.push_back(id);
      order.push_back(id);
    }
    // Cycles: a later node's output, delayed, into an earlier probe's Latest input.
    for (const std::string& id : open_latest) {
      std::string d = "d_" + id;
      const std::string& from = producers[pick(0, static_cast<int>(producers.size()) - 1)];
      nodes.push_back({{"id", d}, {"type", "util.delay"}, {"partition", partition()}, {"params", {{"frames", 1}}}});
      edge(from, d + ".in");
      edges.push_back({{"from", d + ".out"}, {"to", id + ".l"}, {"queue", {{"policy", "latest"}}}});
    }

    int sinks = pick(1, 3);
    for (int i = 0; i < sinks; ++i) {
      std::string id = "k" + std::to_string(i);
      const std::string& from = producers[pick(0, static_cast<int>(producers.size()) - 1)];
      nodes.push_back({{"id", id}, {"type", "test.probe_sink"}, {"partition", partition()}});
      edge(from, id + ".in");
      g.expected[id] = g.expected[from];
      order.push_back(id);
    }
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
      auto& need = g.needed[*it];
      if (!consumers.count(*it)) need = g.expected[*it];  // a sink, or nothing connected: never unwanted
      for (const auto& c : consumers[*it])
        for (auto seq : g.needed[c])
          if (g.expected[*it].count(seq)) need.insert(seq);
    }
    g.doc = {{"format", "mxr.graph"}, {"version", 1}, {"name", "random-" + std::to_string(seed_)},
             {"partitions", partitions}, {"nodes", nodes}, {"edges", edges}};
    return g;
  }

 private:
  int pick(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  double uniform() { return std::uniform_real_distribution<double>(0, 1)(rng_); }
  bool chance(double p) { return uniform() < p; }

  std::mt19937_64 rng_;
  std::uint64_t seed_;
};

// Everything wrong with one run; empty when it kept every promise.
std::vector<std::string> check_run(std::uint64_t seed, const RandomGraph& g) {
  std::vector<std::string> problems;
  Recorder::get().clear();
  Pipeline p = Pipeline::from_text(g.doc.dump(2), "random.json", test_registry());
  p.start();
  if (g.endless) {
    std::this_thread::sleep_for(2ms);
    p.stop();
  }
  if (!p.wait_for(20s)) {
    problems.push_back("the run did not end within 20 s");
    p.stop();
    if (!p.wait_for(10s)) {
      std::fprintf(stderr, "seed %llu: the run hangs even after stop(); graph:\n%s\n",
                   static_cast<unsigned long long>(seed), g.doc.dump(2).c_str());
      std::abort();  // a hung scheduler cannot be unwound
    }
  }
  const bool failed = p.state() == Pipeline::State::Failed;
  if (g.fails_at.empty() && failed) {
    problems.push_back("run failed: " + p.error());
    for (const EdgeStats& e : p.stats().edges)
      if (e.queued > 0) problems.push_back("  left on " + e.from + " -> " + e.to + ": " + std::to_string(e.queued));
  }
  if (failed) {
    if (!g.fails_at.empty() && p.error().find("node '" + g.fails_at + "'") == std::string::npos)
      problems.push_back("the error does not name " + g.fails_at + ": " + p.error());
  }

  RunStats stats = p.stats();
  std::map<std::string, std::int64_t> dropped_in;
  for (const EdgeStats& e : stats.edges) {
    std::string name = e.from + " -> " + e.to;
    if (e.pushed != e.delivered + e.dropped + static_cast<std::int64_t>(e.queued))
      problems.push_back(name + ": pushed " + std::to_string(e.pushed) + " != delivered " + std::to_string(e.delivered) +
                         " + dropped " + std::to_string(e.dropped) + " + queued " + std::to_string(e.queued));
    if (!failed && e.queued != 0) problems.push_back(name + ": " + std::to_string(e.queued) + " left queued at the end");
    dropped_in[e.to.substr(0, e.to.find('.'))] += e.dropped;
  }
  for (const NodeStats& n : stats.nodes)
    if (n.dropped != dropped_in[n.id])
      problems.push_back(n.id + ": dropped " + std::to_string(n.dropped) + " != its input edges' " +
                         std::to_string(dropped_in[n.id]));

  for (const json& node : g.doc["nodes"]) {
    const std::string id = node["id"];
    if (node["type"].get<std::string>().rfind("test.probe", 0) != 0) continue;
    Recorded r = Recorder::get().at(id);
    for (const auto& v : r.violations) problems.push_back(id + ": " + v);
    if (r.opens != 1) problems.push_back(id + ": opened " + std::to_string(r.opens) + " times");
    if (!failed && r.closes != 1) problems.push_back(id + ": closed " + std::to_string(r.closes) + " times");
    if (failed && r.closes > 1) problems.push_back(id + ": closed " + std::to_string(r.closes) + " times");
    if (g.deterministic && !failed) {
      std::set<std::int64_t> got(r.seqs.begin(), r.seqs.end());
      const auto &can = g.expected.at(id), &must = g.needed.at(id);
      bool within = r.seqs.size() == got.size() && std::includes(can.begin(), can.end(), got.begin(), got.end()) &&
                    std::includes(got.begin(), got.end(), must.begin(), must.end());
      if (!within)
        problems.push_back(id + ": fired for " + std::to_string(r.seqs.size()) + " seqs, expected " +
                           std::to_string(must.size()) + " to " + std::to_string(can.size()));
    }
  }
  if (g.deterministic && g.equal_sources && !failed)
    for (const NodeStats& n : stats.nodes)
      if (n.dropped != 0) problems.push_back(n.id + ": dropped " + std::to_string(n.dropped) + " in a lossless graph");
  return problems;
}

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v ? std::atoi(v) : fallback;
}

}  // namespace

TEST_SUITE("scheduler") {

TEST_CASE("random graphs keep the scheduler invariants" * doctest::timeout(300)) {
  std::vector<std::uint64_t> seeds;
  if (const char* one = std::getenv("MXR_RANDOM_SEED")) {
    seeds.push_back(std::strtoull(one, nullptr, 10));
  } else {
    // The same set every run by default, so CI does not fail at random on a graph nobody
    // ran before; MXR_RANDOM_BASE=<n> explores another set.
    std::uint64_t base = std::strtoull(std::getenv("MXR_RANDOM_BASE") ? std::getenv("MXR_RANDOM_BASE") : "20261215", nullptr, 10);
    for (int i = 0; i < env_int("MXR_RANDOM_GRAPHS", kDefaultGraphs); ++i) seeds.push_back(base + static_cast<std::uint64_t>(i) * 7919);
  }
  int deterministic = 0, failing = 0, endless = 0;
  for (std::uint64_t seed : seeds) {
    RandomGraph g = Generator(seed).make();
    deterministic += g.deterministic;
    failing += !g.fails_at.empty();
    endless += g.endless;
    std::vector<std::string> problems;
    try {
      problems = check_run(seed, g);
    } catch (const std::exception& e) {
      problems.push_back(std::string("threw: ") + e.what());
    }
    if (!problems.empty()) {
      auto file = std::filesystem::temp_directory_path() / ("mxr-random-graph-" + std::to_string(seed) + ".json");
      std::ofstream(file) << g.doc.dump(2) << '\n';
      std::string all;
      for (const auto& pr : problems) all += "\n  " + pr;
      FAIL_CHECK("seed " << seed << " (MXR_RANDOM_SEED=" << seed << "), graph " << file.string() << ":" << all
                         << "\n" << g.doc.dump());
      break;
    }
  }
  MESSAGE(seeds.size() << " random graphs: " << deterministic << " deterministic, " << failing
                       << " failing on purpose, " << endless << " endless and stopped");
}

}  // TEST_SUITE
