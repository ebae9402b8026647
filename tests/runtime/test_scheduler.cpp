// Scheduler semantics: chains, joins, fan-out, queue policies, end of stream, failures,
// stop, the main-thread partition. Every test has a timeout: a hang is a failure.
// No commas in the names of these tests: doctest's CMake discovery then loses the suite's
// label, and the test would not run under TSan (ctest -L scheduler).
#include <doctest/doctest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <thread>

#include "runtime/pipeline.hpp"
#include "tests/runtime/graph_helpers.hpp"

using namespace mxr;
using namespace mxr::testing;
using namespace std::chrono_literals;

namespace {

json chain_doc(int length, std::int64_t count, int threads) {
  json nodes = json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", count}}}}});
  json edges = json::array();
  std::string prev = "src.value";
  for (int i = 0; i < length; ++i) {
    std::string id = "p" + std::to_string(i);
    nodes.push_back({{"id", id}, {"type", "util.passthrough"}});
    edges.push_back({{"from", prev}, {"to", id + ".in"}});
    prev = id + ".out";
  }
  nodes.push_back({{"id", "rec"}, {"type", "test.record"}});
  edges.push_back({{"from", prev}, {"to", "rec.in"}});
  return graph_doc(nodes, edges, threads);
}

std::vector<std::int64_t> iota(std::int64_t from, std::int64_t n) {
  std::vector<std::int64_t> v(static_cast<std::size_t>(n));
  std::iota(v.begin(), v.end(), from);
  return v;
}

}  // namespace

TEST_SUITE("scheduler") {

TEST_CASE("a chain delivers every packet in order and closes (1 and 4 threads)" * doctest::timeout(30)) {
  for (int threads : {1, 4}) {
    CAPTURE(threads);
    RunStats stats = run_doc(chain_doc(10, 2000, threads));
    Recorded r = Recorder::get().at("rec");
    CHECK(r.seqs == iota(0, 2000));
    CHECK(r.values == iota(0, 2000));
    CHECK(r.closed);
    CHECK(stats.frames == 2000);
    CHECK(node_stats(stats, "p5").fired == 2000);
    CHECK(node_stats(stats, "rec").dropped == 0);
    for (const auto& e : stats.edges) CHECK(e.high_water <= static_cast<std::size_t>(e.capacity));
  }
}

TEST_CASE("--frames caps every source" * doctest::timeout(30)) {
  RunStats stats = run_doc(chain_doc(2, -1, 2), {25, ""});
  CHECK(Recorder::get().at("rec").seqs == iota(0, 25));
  CHECK(stats.frames == 25);
}

TEST_CASE("fan-out of 4 shares one image: same pixels pointer in every consumer" * doctest::timeout(30)) {
  json nodes = json::array({{{"id", "src"}, {"type", "source.test_pattern"},
                             {"params", {{"pattern", "noise"}, {"width", 64}, {"height", 48}, {"count", 20}}}}});
  json edges = json::array();
  for (int i = 0; i < 4; ++i) {
    std::string id = "m" + std::to_string(i);
    nodes.push_back({{"id", id}, {"type", "test.mat_record"}});
    edges.push_back({{"from", "src.image"}, {"to", id + ".image"}});
  }
  run_doc(graph_doc(nodes, edges, 2));
  Recorded r0 = Recorder::get().at("m0");
  REQUIRE(r0.data.size() == 20);
  for (int i = 1; i < 4; ++i) {
    Recorded ri = Recorder::get().at("m" + std::to_string(i));
    CHECK(ri.seqs == r0.seqs);
    CHECK(ri.data == r0.data);
  }
}

TEST_CASE("queue policies: exact drop counts from a deterministic burst" * doctest::timeout(30)) {
  // One firing emits 10 packets at once into a queue of capacity 3.
  auto doc = [](const char* policy, int capacity) {
    json q = {{"policy", policy}};
    if (std::string(policy) != "latest") q["capacity"] = capacity;
    return graph_doc(json::array({{{"id", "src"}, {"type", "test.burst"}, {"params", {{"burst", 10}, {"firings", 1}}}},
                                  {{"id", "rec"}, {"type", "test.record"}}}),
                     json::array({{{"from", "src.out"}, {"to", "rec.in"}, {"queue", q}}}), 1);
  };
  SUBCASE("drop_oldest keeps the newest 3") {
    RunStats s = run_doc(doc("drop_oldest", 3));
    CHECK(Recorder::get().at("rec").seqs == std::vector<std::int64_t>{7, 8, 9});
    CHECK(node_stats(s, "rec").dropped == 7);
    CHECK(s.edges[0].dropped == 7);
  }
  SUBCASE("latest keeps the newest 1") {
    RunStats s = run_doc(doc("latest", 1));
    CHECK(Recorder::get().at("rec").seqs == std::vector<std::int64_t>{9});
    CHECK(node_stats(s, "rec").dropped == 9);
  }
  SUBCASE("block loses nothing") {
    RunStats s = run_doc(doc("block", 3));
    CHECK(Recorder::get().at("rec").seqs == iota(0, 10));
    CHECK(node_stats(s, "rec").dropped == 0);
  }
}

TEST_CASE("block is lossless back-pressure behind a slow consumer" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 200}}}},
                                    {{"id", "slow"}, {"type", "test.filter"}, {"params", {{"sleep_us", 200}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "slow.in"}, {"queue", {{"capacity", 2}}}},
                                    {{"from", "slow.out"}, {"to", "rec.in"}}}),
                       2);
  RunStats s = run_doc(doc);
  CHECK(Recorder::get().at("rec").seqs == iota(0, 200));
  CHECK(s.edges[0].high_water <= 2);
  CHECK(s.edges[0].dropped == 0);
}

TEST_CASE("a diamond with unequal capacities and a slow branch joins every frame" * doctest::timeout(30)) {
  //        +-> fast (capacity 1) -+
  //  src --+                      +--> add --> rec
  //        +-> slow (capacity 8) -+
  for (int threads : {1, 4}) {
    CAPTURE(threads);
    json doc = graph_doc(
        json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 300}}}},
                     {{"id", "fast"}, {"type", "util.passthrough"}},
                     {{"id", "slow"}, {"type", "test.filter"}, {"params", {{"sleep_us", 50}}}},
                     {{"id", "add"}, {"type", "test.add"}},
                     {{"id", "rec"}, {"type", "test.record"}}}),
        json::array({{{"from", "src.value"}, {"to", "fast.in"}, {"queue", {{"capacity", 1}}}},
                     {{"from", "src.value"}, {"to", "slow.in"}, {"queue", {{"capacity", 8}}}},
                     {{"from", "fast.out"}, {"to", "add.a"}, {"queue", {{"capacity", 1}}}},
                     {{"from", "slow.out"}, {"to", "add.b"}, {"queue", {{"capacity", 8}}}},
                     {{"from", "add.sum"}, {"to", "rec.in"}}}),
        threads);
    RunStats s = run_doc(doc);
    Recorded r = Recorder::get().at("rec");
    CHECK(r.seqs == iota(0, 300));
    std::vector<std::int64_t> doubled;
    for (std::int64_t i = 0; i < 300; ++i) doubled.push_back(2 * i);
    CHECK(r.values == doubled);
    CHECK(node_stats(s, "add").dropped == 0);
  }
}

TEST_CASE("a join drops stale packets when one branch skips frames and never hangs" * doctest::timeout(30)) {
  // `skip` drops seqs 0, 3, 6, ..., 27 of 0..29: the join fires for the other 20 and
  // drops the 10 unmatched packets from its other input as stale.
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 30}}}},
                                    {{"id", "skip"}, {"type", "test.filter"}, {"params", {{"every", 3}}}},
                                    {{"id", "add"}, {"type", "test.add"}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "add.a"}},
                                    {{"from", "src.value"}, {"to", "skip.in"}},
                                    {{"from", "skip.out"}, {"to", "add.b"}},
                                    {{"from", "add.sum"}, {"to", "rec.in"}}}),
                       2);
  RunStats s = run_doc(doc);
  std::vector<std::int64_t> expected;
  for (std::int64_t i = 0; i < 30; ++i)
    if (i % 3) expected.push_back(i);
  CHECK(Recorder::get().at("rec").seqs == expected);
  CHECK(node_stats(s, "add").dropped == 10);
}

TEST_CASE("a join whose branch swallows packets under back-pressure does not deadlock" * doctest::timeout(30)) {
  // `skip` drops every other frame while the direct edge has capacity 1: without the
  // stall relief the source would wait on a full queue the join cannot drain.
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 50}}}},
                                    {{"id", "skip"}, {"type", "test.filter"}, {"params", {{"every", 2}}}},
                                    {{"id", "add"}, {"type", "test.add"}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "add.a"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "src.value"}, {"to", "skip.in"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "skip.out"}, {"to", "add.b"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "add.sum"}, {"to", "rec.in"}}}),
                       1);
  run_doc(doc);
  Recorded r = Recorder::get().at("rec");
  CHECK(r.seqs.size() == 25);
  for (std::size_t i = 0; i < r.seqs.size(); ++i) CHECK(r.values[i] == 2 * r.seqs[i]);
}

TEST_CASE("a node that throws stops the run naming id and type and seq" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 100}}}},
                                    {{"id", "boom"}, {"type", "test.throw"}, {"params", {{"at", 3}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "boom.in"}}, {{"from", "boom.out"}, {"to", "rec.in"}}}), 2);
  CHECK_THROWS_WITH_AS(run_doc(doc), "node 'boom' (test.throw) failed at seq 3: bad frame", Error);
  // The run stops at once: on 2 threads rec may not have taken seq 2 (or 1) when boom
  // fails at 3, so it holds an in-order prefix of 0..2, and never the failing seq or later.
  Recorded r = Recorder::get().at("rec");
  CHECK(r.seqs.size() <= 3);
  CHECK(r.seqs == iota(0, static_cast<std::int64_t>(r.seqs.size())));
}

TEST_CASE("on_error skip drops the failing frame and counts it" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 10}}}},
                                    {{"id", "boom"}, {"type", "test.throw"}, {"on_error", "skip"}, {"params", {{"at", 3}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "boom.in"}}, {{"from", "boom.out"}, {"to", "rec.in"}}}), 2);
  RunStats s = run_doc(doc);
  CHECK(Recorder::get().at("rec").seqs == std::vector<std::int64_t>{0, 1, 2, 4, 5, 6, 7, 8, 9});
  CHECK(node_stats(s, "boom").errors == 1);
}

TEST_CASE("request_stop ends an endless source and drains the graph" * doctest::timeout(30)) {
  Recorder::get().clear();
  Graph g = load(chain_doc(3, -1, 2));
  Scheduler s(g);
  s.open();
  std::thread stopper([&] {
    while (Recorder::get().at("rec").seqs.size() < 100) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    s.request_stop();
  });
  s.run();
  stopper.join();
  Recorded r = Recorder::get().at("rec");
  CHECK(r.seqs.size() >= 100);
  CHECK(r.seqs == iota(0, static_cast<std::int64_t>(r.seqs.size())));  // drained: nothing lost
  CHECK(r.closed);
}

TEST_CASE("a sink that ends the stream (a closed window) stops the sources and the run drains" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", -1}}}},
                                    {{"id", "stop"}, {"type", "test.stopper"}, {"params", {{"at", 20}}}}}),
                       json::array({{{"from", "src.value"}, {"to", "stop.in"}, {"queue", {{"capacity", 2}}}}}), 2);
  run_doc(doc);
  Recorded r = Recorder::get().at("stop");
  REQUIRE(r.seqs.size() >= 21);
  CHECK(r.seqs.size() <= 21 + 3);  // what was already queued or in the source's hands drains
  CHECK(r.seqs == iota(0, static_cast<std::int64_t>(r.seqs.size())));
  CHECK(r.closed);
}

TEST_CASE("a main_thread partition runs on the thread that called run()" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 50}}}},
                                    {{"id", "rec"}, {"type", "test.record"}, {"partition", "main"}}}),
                       json::array({{{"from", "src.value"}, {"to", "rec.in"}}}), 2);
  doc["partitions"]["main"] = {{"main_thread", true}};
  run_doc(doc);
  Recorded r = Recorder::get().at("rec");
  REQUIRE(r.threads.size() == 50);
  for (auto id : r.threads) CHECK(id == std::this_thread::get_id());
}

TEST_CASE("a Latest input fires on news and sees the newest value" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "test.burst"}, {"params", {{"burst", 5}, {"firings", 1}}}},
                                    {{"id", "rec"}, {"type", "test.latest_record"}}}),
                       json::array({{{"from", "src.out"}, {"to", "rec.in"}, {"queue", {{"policy", "latest"}}}}}), 1);
  run_doc(doc);
  Recorded r = Recorder::get().at("rec");
  CHECK(r.values == std::vector<std::int64_t>{4});
}

TEST_CASE("util.delay shifts seqs and lets a cycle through" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 5}}}},
                                    {{"id", "d"}, {"type", "util.delay"}, {"params", {{"frames", 2}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "d.in"}}, {{"from", "d.out"}, {"to", "rec.in"}}}), 1);
  run_doc(doc);
  Recorded r = Recorder::get().at("rec");
  CHECK(r.seqs == iota(2, 5));
  CHECK(r.values == iota(0, 5));
}

TEST_CASE("stats: per-node counts and a latency per frame" * doctest::timeout(30)) {
  RunStats s = run_doc(chain_doc(2, 100, 2));
  CHECK(s.latency.count() == 100);
  CHECK(node_stats(s, "src").fired == 100);
  CHECK(node_stats(s, "rec").process.count() == 100);
  json j = s.to_json();
  CHECK(j["frames"] == 100);
  CHECK(j["nodes"]["p1"]["type"] == "util.passthrough");
  CHECK(j["nodes"]["p1"]["fired"] == 100);
  CHECK(j["latency_ms"].contains("p99"));
}

// Issue 11 section 3: each case reproduced as it was reported, then fixed.

TEST_CASE("a join of two sources of different lengths ends and stops the longer one and closes every node" * doctest::timeout(30)) {
  // The reported case: count 10 into one input, count 100 into the other, then a sink.
  json doc = graph_doc(json::array({{{"id", "short"}, {"type", "source.counter"}, {"params", {{"count", 10}}}},
                                    {{"id", "long"}, {"type", "source.counter"}, {"params", {{"count", 100}}}},
                                    {{"id", "add"}, {"type", "test.add"}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "short.value"}, {"to", "add.a"}},
                                    {{"from", "long.value"}, {"to", "add.b"}},
                                    {{"from", "add.sum"}, {"to", "rec.in"}}}),
                       2);
  for (int run = 0; run < 20; ++run) {
    CAPTURE(run);
    RunStats s = run_doc(doc);
    Recorded r = Recorder::get().at("rec");
    CHECK(r.seqs == iota(0, 10));
    CHECK(r.closed);
    // The longer source stopped soon after the join closed: what it still emitted is
    // dropped and counted, not queued for ever.
    CHECK(node_stats(s, "long").fired < 100);
    const EdgeStats& b = s.edges[1];
    CHECK(b.to == "add.b");
    CHECK(b.queued == 0);
    CHECK(b.dropped == b.pushed - 10);
    CHECK(node_stats(s, "add").dropped == b.dropped);
    for (const auto& e : s.edges) CHECK(e.pushed == e.delivered + e.dropped);
  }
}

TEST_CASE("a source fanning out to a short join and a sink keeps going for the sink" * doctest::timeout(30)) {
  //   short(5) --> add.a
  //   long(50) --> add.b --> rec
  //        \-----> all (test.record)
  json doc = graph_doc(json::array({{{"id", "short"}, {"type", "source.counter"}, {"params", {{"count", 5}}}},
                                    {{"id", "long"}, {"type", "source.counter"}, {"params", {{"count", 50}}}},
                                    {{"id", "add"}, {"type", "test.add"}},
                                    {{"id", "rec"}, {"type", "test.record"}},
                                    {{"id", "all"}, {"type", "test.record"}}}),
                       json::array({{{"from", "short.value"}, {"to", "add.a"}},
                                    {{"from", "long.value"}, {"to", "add.b"}},
                                    {{"from", "long.value"}, {"to", "all.in"}},
                                    {{"from", "add.sum"}, {"to", "rec.in"}}}),
                       2);
  run_doc(doc);
  CHECK(Recorder::get().at("rec").seqs == iota(0, 5));
  CHECK(Recorder::get().at("all").seqs == iota(0, 50));
}


TEST_CASE("a paced source in one partition feeding a slower consumer in another does not hang" * doctest::timeout(60)) {
  // The reported shape of every live-camera graph: a source at 200 Hz in partition A, a
  // consumer taking 6 ms a frame in partition B, lossless edges of capacity 1.
  json doc = graph_doc(json::array({{{"id", "cam"}, {"type", "source.counter"}, {"partition", "a"},
                                     {"params", {{"count", 40}, {"fps", 200}}}},
                                    {{"id", "slow"}, {"type", "test.filter"}, {"partition", "b"}, {"params", {{"sleep_us", 6000}}}},
                                    {{"id", "rec"}, {"type", "test.record"}, {"partition", "b"}}}),
                       json::array({{{"from", "cam.value"}, {"to", "slow.in"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "slow.out"}, {"to", "rec.in"}, {"queue", {{"capacity", 1}}}}}),
                       1);
  doc["partitions"] = {{"a", {{"threads", 1}}}, {"b", {{"threads", 1}}}};
  Recorder::get().clear();
  Pipeline p = Pipeline::from_text(doc.dump(), "test.json", test_registry());
  p.start();
  bool ended = p.wait_for(30s);  // 40 frames of 6 ms: a quarter of a second when nothing hangs
  CHECK(ended);
  if (!ended) p.stop();
  p.wait();
  CHECK(Recorder::get().at("rec").seqs == iota(0, 40));
}

TEST_CASE("threads sharing a paced partition sleep between frames instead of waking each other" * doctest::timeout(60)) {
  // A 30 fps photo into ArUco in a 2-thread pool, rendered in another partition, took a
  // whole core of CPU: each thread of the pool that woke cleared the other's timer, found
  // the source not yet due and no timer armed, and woke the other: 570 wake-ups a frame
  // there, 65 here. A frame needs a few (the timer, the hand-over).
  json doc = graph_doc(json::array({{{"id", "cam"}, {"type", "source.counter"}, {"partition", "a"},
                                     {"params", {{"count", 40}, {"fps", 200}}}},
                                    {{"id", "rec"}, {"type", "test.record"}, {"partition", "b"}}}),
                       json::array({{{"from", "cam.value"}, {"to", "rec.in"}}}), 1);
  doc["partitions"] = {{"a", {{"threads", 2}}}, {"b", {{"threads", 1}}}};
  Recorder::get().clear();
  Pipeline p = Pipeline::from_text(doc.dump(), "test.json", test_registry());
  p.run();
  CHECK(Recorder::get().at("rec").seqs == iota(0, 40));
  const RunStats stats = p.stats();
  CAPTURE(stats.wakeups);
  CHECK(stats.wakeups <= 10 * 40);
}

TEST_CASE("under back-pressure the nodes of one partition run on both of its threads" * doctest::timeout(60)) {
  // src -> a -> b -> rec, capacity 1, a and b sleep 3 ms: b working on frame n while a
  // works on n + 1 needs the thread that takes b's input to wake the other for a.
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 30}}}},
                                    {{"id", "a"}, {"type", "test.slow"}, {"params", {{"sleep_us", 3000}}}},
                                    {{"id", "b"}, {"type", "test.slow"}, {"params", {{"sleep_us", 3000}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "a.in"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "a.out"}, {"to", "b.in"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "b.out"}, {"to", "rec.in"}, {"queue", {{"capacity", 1}}}}}),
                       2);
  run_doc(doc);
  Recorded a = Recorder::get().at("a"), b = Recorder::get().at("b");
  REQUIRE(a.spans.size() == 30);
  REQUIRE(b.spans.size() == 30);
  // How many of b's firings ran while a was firing too.
  int overlapping = 0;
  for (auto [b0, b1] : b.spans)
    for (auto [a0, a1] : a.spans)
      if (a0 < b1 && b0 < a1) {
        ++overlapping;
        break;
      }
  CAPTURE(overlapping);
  CHECK(overlapping >= 15);  // serialized on one thread it is 0
  CHECK(Recorder::get().at("rec").seqs == iota(0, 30));
}

TEST_CASE("a join fed by a latest edge fires only for sets whose seqs match" * doctest::timeout(30)) {
  // Found by the random graphs: the source replaced the packet waiting on the latest edge
  // after the join's set was matched and before its thread took it.
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "test.probe_source"}, {"partition", "a"}, {"params", {{"count", 300}}}},
                                    {{"id", "join"}, {"type", "test.probe"}, {"partition", "b"}},
                                    {{"id", "rec"}, {"type", "test.probe_sink"}, {"partition", "b"}}}),
                       json::array({{{"from", "src.out"}, {"to", "join.a"}, {"queue", {{"policy", "latest"}}}},
                                    {{"from", "src.out"}, {"to", "join.b"}, {"queue", {{"capacity", 2}}}},
                                    {{"from", "join.out"}, {"to", "rec.in"}}}),
                       1);
  doc["partitions"] = {{"a", {{"threads", 1}}}, {"b", {{"threads", 1}}}};
  for (int run = 0; run < 10; ++run) {
    CAPTURE(run);
    RunStats s = run_doc(doc);
    Recorded join = Recorder::get().at("join");
    CHECK(join.violations.empty());
    if (!join.violations.empty()) MESSAGE(join.violations.front());
    // Each value is the sum of two equal seqs.
    std::size_t mismatched = 0;
    for (std::size_t i = 0; i < join.seqs.size(); ++i) mismatched += join.values[i] != 2 * join.seqs[i];
    CHECK(mismatched == 0);
    CHECK(node_stats(s, "join").fired == static_cast<std::int64_t>(join.seqs.size()));
  }
}

TEST_CASE("a full block edge into a join's latest input does not stall the graph" * doctest::timeout(30)) {
  // Found by the random graphs: src is held back by the full edge into join.l while the
  // join waits for its Seq input, which only src can feed (the filter passes odd seqs).
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 20}}}},
                                    {{"id", "odd"}, {"type", "test.filter"}, {"params", {{"every", 2}}}},
                                    {{"id", "join"}, {"type", "test.probe"}},
                                    {{"id", "rec"}, {"type", "test.probe_sink"}}}),
                       json::array({{{"from", "src.value"}, {"to", "odd.in"}},
                                    {{"from", "odd.out"}, {"to", "join.a"}},
                                    {{"from", "src.value"}, {"to", "join.l"}, {"queue", {{"capacity", 1}}}},
                                    {{"from", "join.out"}, {"to", "rec.in"}}}),
                       2);
  for (int run = 0; run < 10; ++run) {
    CAPTURE(run);
    RunStats s = run_doc(doc);
    std::vector<std::int64_t> odd;
    for (std::int64_t i = 1; i < 20; i += 2) odd.push_back(i);
    CHECK(Recorder::get().at("rec").seqs == odd);
    const EdgeStats& l = s.edges[2];
    CHECK(l.to == "join.l");
    CHECK(l.pushed == 20);
    CHECK(l.pushed == l.delivered + l.dropped);
  }
}

TEST_CASE("latency counts each frame once however many sinks it reaches" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 100}}}},
                                    {{"id", "k1"}, {"type", "test.record"}},
                                    {{"id", "k2"}, {"type", "test.record"}},
                                    {{"id", "k3"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "k1.in"}},
                                    {{"from", "src.value"}, {"to", "k2.in"}},
                                    {{"from", "src.value"}, {"to", "k3.in"}}}),
                       2);
  RunStats s = run_doc(doc);
  CHECK(s.latency.count() == 100);
}

TEST_CASE("--trace streams to its file while the graph runs and the file is a whole trace" * doctest::timeout(60)) {
  auto file = std::filesystem::temp_directory_path() / ("mxr-trace-" + std::to_string(::getpid()) + ".json");
  RunOptions options;
  options.trace = file.string();
  Recorder::get().clear();
  Graph g = load(chain_doc(3, -1, 2));
  Scheduler s(g, options);
  s.open();
  std::thread stopper([&] {
    // Events reach the file during the run, not only at its end.
    while (!std::filesystem::exists(file) || std::filesystem::file_size(file) < 100000)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    s.request_stop();
  });
  s.run();
  stopper.join();
  RunStats stats = s.stats();
  std::ifstream in(file);
  json trace = json::parse(in);
  std::int64_t firings = 0, closes = 0;
  for (const auto& e : trace["traceEvents"]) {
    if (e["ph"] != "X") continue;
    if (e["name"].get<std::string>().ends_with("(close)")) ++closes;
    else ++firings;
  }
  std::int64_t fired = 0;
  for (const auto& n : stats.nodes) fired += n.fired;
  CHECK(closes == 5);
  CHECK(firings >= fired);  // plus a source's last call, which only ends its stream
  CHECK(firings <= fired + 1);
  std::filesystem::remove(file);
}

// Firings (not closes) per pool thread, the trace's tid, of the nodes whose id starts with `prefix`.
std::map<int, std::int64_t> firings_per_thread(const json& doc, const std::string& prefix) {
  auto file = std::filesystem::temp_directory_path() / ("mxr-threads-" + std::to_string(::getpid()) + ".json");
  RunOptions options;
  options.trace = file.string();
  run_doc(doc, options);
  std::ifstream in(file);
  const json trace = json::parse(in);
  std::filesystem::remove(file);
  std::map<int, std::int64_t> per_thread;
  for (const auto& e : trace["traceEvents"]) {
    const std::string name = e.value("name", "");
    if (e["ph"] == "X" && name.rfind(prefix, 0) == 0 && !name.ends_with("(close)")) ++per_thread[e["tid"].get<int>()];
  }
  return per_thread;
}

TEST_CASE("a pool runs every cheap firing of a chain once and shares firings that are not cheap" *
          doctest::timeout(60)) {
  // Cheap firings stay with the thread in one (bench_runtime's BM_Chain shows what that
  // saves); which thread runs them follows the OS's timing, so only the count is checked.
  const auto cheap = firings_per_thread(chain_doc(10, 3000, 2), "p");
  std::int64_t total = 0, most = 0;
  for (const auto& [tid, n] : cheap) total += n, most = std::max(most, n);
  CHECK(total == 30000);
  MESSAGE("cheap firings on the busiest thread: " << most << " of " << total);

  // Two chains of 1 ms firings keep both threads busy.
  json nodes = json::array(), edges = json::array();
  for (const std::string c : {"a", "b"}) {
    nodes.push_back({{"id", "src_" + c}, {"type", "source.counter"}, {"params", {{"count", 20}}}});
    std::string prev = "src_" + c + ".value";
    for (int i = 0; i < 2; ++i) {
      const std::string id = "work_" + c + std::to_string(i);
      nodes.push_back({{"id", id}, {"type", "util.fault"}, {"params", {{"busy_us", 1000}}}});
      edges.push_back({{"from", prev}, {"to", id + ".in"}});
      prev = id + ".out";
    }
    nodes.push_back({{"id", "rec_" + c}, {"type", "test.record"}});
    edges.push_back({{"from", prev}, {"to", "rec_" + c + ".in"}});
  }
  const auto heavy = firings_per_thread(graph_doc(nodes, edges, 2), "work_");
  REQUIRE(heavy.size() == 2);
  for (const auto& thread : heavy) {  // not a structured binding: clang 14 cannot CAPTURE one
    CAPTURE(thread.first);
    CHECK(thread.second >= 10);  // of 80: each thread that starts one wakes the other for what is left
  }
}

TEST_CASE("a trace file that cannot be written is an error at open" * doctest::timeout(30)) {
  RunOptions options;
  options.trace = "/nonexistent-folder/trace.json";
  Graph g = load(chain_doc(1, 5, 1));
  Scheduler s(g, options);
  CHECK_THROWS_WITH_AS(s.open(), "cannot write trace file '/nonexistent-folder/trace.json'", Error);
}

// Issue 11 section 3, fault injection.

TEST_CASE("util.fault behind a latest edge never backs up the source" * doctest::timeout(60)) {
  //   src --> fast (every frame)
  //     \--latest--> fault (5 ms a frame) --> slow_rec
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 200}}}},
                                    {{"id", "fast"}, {"type", "test.record"}},
                                    {{"id", "fault"}, {"type", "util.fault"}, {"params", {{"sleep_us", 5000}}}},
                                    {{"id", "slow_rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "fast.in"}},
                                    {{"from", "src.value"}, {"to", "fault.in"}, {"queue", {{"policy", "latest"}}}},
                                    {{"from", "fault.out"}, {"to", "slow_rec.in"}}}),
                       2);
  RunStats s = run_doc(doc);
  CHECK(Recorder::get().at("fast").seqs == iota(0, 200));
  // While the fault node slept through a few frames the source went on; the frames it
  // missed were replaced in its mailbox and counted.
  std::int64_t slow = node_stats(s, "fault").fired;
  CHECK(slow < 100);
  CHECK(slow + node_stats(s, "fault").dropped == 200);
}

TEST_CASE("util.fault throws at a seq or at random with a seed and skips with on_error" * doctest::timeout(30)) {
  auto doc = [](json params, bool skip) {
    json fault = {{"id", "fault"}, {"type", "util.fault"}, {"params", params}};
    if (skip) fault["on_error"] = "skip";
    return graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 100}}}},
                                  fault,
                                  {{"id", "rec"}, {"type", "test.record"}}}),
                     json::array({{{"from", "src.value"}, {"to", "fault.in"}}, {{"from", "fault.out"}, {"to", "rec.in"}}}), 2);
  };
  CHECK_THROWS_WITH_AS(run_doc(doc({{"throw_at", 7}}, false)), "node 'fault' (util.fault) failed at seq 7: util.fault: throw_at 7", Error);
  RunStats s = run_doc(doc({{"throw_at", 7}}, true));
  std::vector<std::int64_t> without7 = iota(0, 100);
  without7.erase(without7.begin() + 7);
  CHECK(Recorder::get().at("rec").seqs == without7);
  CHECK(node_stats(s, "fault").errors == 1);
  // The same seed gives the same failures.
  run_doc(doc({{"throw_p", 0.3}, {"seed", 42}}, true));
  std::vector<std::int64_t> first = Recorder::get().at("rec").seqs;
  run_doc(doc({{"throw_p", 0.3}, {"seed", 42}}, true));
  CHECK(Recorder::get().at("rec").seqs == first);
  CHECK(first.size() > 40);
  CHECK(first.size() < 95);
}

TEST_CASE("util.fault stalls once at a seq and the graph goes on after it" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 20}}}},
                                    {{"id", "fault"}, {"type", "util.fault"}, {"params", {{"stall_at", 5}, {"stall_ms", 50}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "fault.in"}}, {{"from", "fault.out"}, {"to", "rec.in"}}}), 2);
  RunStats s = run_doc(doc);
  CHECK(Recorder::get().at("rec").seqs == iota(0, 20));
  CHECK(node_stats(s, "fault").process.percentile_ms(1.0) >= 45);
}

}  // TEST_SUITE
