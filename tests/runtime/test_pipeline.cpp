// The embedding API: Pipeline (load, run here or on its own thread, stop, wait, stats),
// taps on outputs with their three policies, and source.push fed by the test. (Test names
// without commas: see test_scheduler.cpp.)
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

#include <opencv2/core.hpp>
#include <thread>
#include <vector>

#include "runtime/heap.hpp"
#include "runtime/pipeline.hpp"
#include "tests/runtime/graph_helpers.hpp"

using namespace mxr;
using namespace mxr::testing;
using namespace std::chrono_literals;

namespace {

Pipeline pipeline(const json& doc) {
  Recorder::get().clear();
  return Pipeline::from_text(doc.dump(2), "test.json", test_registry());
}

// source.counter (count) -> rec (test.record)
json counter_to_record(std::int64_t count) {
  return graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", count}}}},
                                {{"id", "rec"}, {"type", "test.record"}}}),
                   json::array({{{"from", "src.value"}, {"to", "rec.in"}}}), 2);
}

// source.push (int) -> rec (test.record)
json push_to_record(int capacity, const char* policy) {
  return graph_doc(json::array({{{"id", "in"}, {"type", "source.push"},
                                 {"params", {{"type", "int"}, {"capacity", capacity}, {"policy", policy}}}},
                                {{"id", "rec"}, {"type", "test.record"}}}),
                   json::array({{{"from", "in.out"}, {"to", "rec.in"}}}), 2);
}

std::vector<std::int64_t> read_all(Tap& tap) {
  std::vector<std::int64_t> seqs;
  for (const Packet& p : tap) seqs.push_back(p.seq());
  return seqs;
}

std::vector<std::int64_t> iota(std::int64_t from, std::int64_t n) {
  std::vector<std::int64_t> v;
  for (std::int64_t i = 0; i < n; ++i) v.push_back(from + i);
  return v;
}

}  // namespace

TEST_SUITE("scheduler") {

TEST_CASE("pipeline: run on the calling thread with a block tap that sees every packet" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(500));
  auto tap = p.tap("src.value", {.capacity = 2, .policy = QueuePolicy::Block});
  CHECK(p.state() == Pipeline::State::Loaded);
  std::vector<std::int64_t> values;
  std::thread reader([&] {
    for (const Packet& packet : *tap) values.push_back(packet.get<std::int64_t>());
  });
  p.run();
  reader.join();
  CHECK(p.state() == Pipeline::State::Succeeded);
  CHECK(values == iota(0, 500));
  CHECK(Recorder::get().at("rec").seqs == iota(0, 500));
  CHECK(tap->offered() == 500);
  CHECK(tap->dropped() == 0);
  CHECK(tap->ended());
  CHECK(p.stats().frames == 500);
}

TEST_CASE("a node is told which of its outputs an edge or a tap reads" * doctest::timeout(30)) {
  const json doc = graph_doc(json::array({{{"id", "src"}, {"type", "test.outputs"}, {"params", {{"count", 4}}}},
                                          {{"id", "rec"}, {"type", "test.record"}}}),
                             json::array({{{"from", "src.a"}, {"to", "rec.in"}}}), 2);
  Pipeline edge_only = pipeline(doc);
  edge_only.run();
  CHECK(Recorder::get().at("src").values == std::vector<std::int64_t>(4, 1));
  CHECK(Recorder::get().at("rec").seqs == iota(0, 4));

  Pipeline tapped = pipeline(doc);
  auto tap = tapped.tap("src.b", {.capacity = 4, .policy = QueuePolicy::Block});
  tapped.run();
  CHECK(Recorder::get().at("src").values == std::vector<std::int64_t>(4, 3));
  CHECK(read_all(*tap) == iota(0, 4));
}

TEST_CASE("pipeline: start then read a tap to its end then wait" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(300));
  auto tap = p.tap("src.value");
  p.start();
  CHECK(read_all(*tap) == iota(0, 300));
  p.wait();
  CHECK(p.state() == Pipeline::State::Succeeded);
  CHECK(p.error().empty());
  json stats = p.stats().to_json();
  CHECK(stats["nodes"]["rec"]["fired"] == 300);
}

TEST_CASE("pipeline: start() opens and runs a main_thread partition on the thread it makes" * doctest::timeout(30)) {
  json doc = counter_to_record(20);
  doc["partitions"]["main"] = {{"main_thread", true}};
  doc["nodes"][1]["partition"] = "main";
  Pipeline p = pipeline(doc);
  p.start();
  p.wait();
  Recorded r = Recorder::get().at("rec");
  REQUIRE(r.threads.size() == 20);
  CHECK(r.opened_on != std::this_thread::get_id());
  for (auto id : r.threads) CHECK(id == r.opened_on);  // as render.scene's GL context needs
}

TEST_CASE("pipeline: start() after open() refuses a main_thread partition and run() then runs it here" * doctest::timeout(30)) {
  json doc = counter_to_record(20);
  doc["partitions"]["main"] = {{"main_thread", true}};
  doc["nodes"][1]["partition"] = "main";
  Pipeline p = pipeline(doc);
  p.open();
  CHECK_THROWS_WITH_AS(p.start(), doctest::Contains("partition 'main' is main_thread"), Error);
  CHECK_THROWS_WITH_AS(p.start(), doctest::Contains("call start() without open()"), Error);
  CHECK(p.state() == Pipeline::State::Loaded);
  p.run();  // on the thread that opened it
  CHECK(p.state() == Pipeline::State::Succeeded);
  Recorded r = Recorder::get().at("rec");
  REQUIRE(r.threads.size() == 20);
  CHECK(r.opened_on == std::this_thread::get_id());
  for (auto id : r.threads) CHECK(id == r.opened_on);
}

TEST_CASE("pipeline: start() after open() runs a graph without a main_thread partition" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(20));
  p.open();
  p.start();
  p.wait();
  CHECK(Recorder::get().at("rec").seqs == iota(0, 20));
}

TEST_CASE("pipeline: start() throws what opening throws and the pipeline has failed" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.video"}, {"params", {{"path", "no-such-video.avi"}}}},
                                    {{"id", "out"}, {"type", "sink.null"}}}),
                       json::array({{{"from", "src.image"}, {"to", "out.in"}}}), 2);
  Pipeline p = pipeline(doc);
  CHECK_THROWS_WITH_AS(p.start(), doctest::Contains("node 'src' (source.video): video file"), Error);
  CHECK(p.state() == Pipeline::State::Failed);
  CHECK_THROWS_WITH_AS(p.wait(), doctest::Contains("does not exist"), Error);
}

TEST_CASE("pipeline: a latest tap nobody reads never slows the graph" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(1000));
  auto tap = p.tap("src.value", {.capacity = 1, .policy = QueuePolicy::Latest});
  p.run();
  CHECK(Recorder::get().at("rec").seqs.size() == 1000);
  Packet last;
  REQUIRE(tap->next(last, 0s) == Tap::Status::Ok);
  CHECK(last.seq() == 999);  // the newest
  CHECK(tap->next(last, 0s) == Tap::Status::Ended);
  CHECK(tap->offered() == 1000);
  CHECK(tap->dropped() == 999);
}

TEST_CASE("pipeline: a drop_oldest tap keeps the newest and counts the rest" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(100));
  auto tap = p.tap("src.value", {.capacity = 3, .policy = QueuePolicy::DropOldest});
  p.run();
  CHECK(read_all(*tap) == std::vector<std::int64_t>{97, 98, 99});
  CHECK(tap->dropped() == 97);
}

TEST_CASE("pipeline: a full block tap holds back its producer losslessly" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(50));
  auto tap = p.tap("src.value", {.capacity = 2, .policy = QueuePolicy::Block});
  p.start();
  // Nobody reads: the source fills the tap and stops; its consumer saw only those two.
  CHECK_FALSE(p.wait_for(200ms));
  CHECK(p.state() == Pipeline::State::Running);
  CHECK(Recorder::get().at("rec").seqs == iota(0, 2));
  CHECK(read_all(*tap) == iota(0, 50));
  p.wait();
  CHECK(Recorder::get().at("rec").seqs == iota(0, 50));
  CHECK(tap->dropped() == 0);
}

TEST_CASE("pipeline: a block tap that holds the whole stream lets the run end before it is read" * doctest::timeout(30)) {
  // The source's stream ends at its count without one more call, which the full tap would
  // hold back for ever.
  Pipeline p = pipeline(counter_to_record(5));
  auto tap = p.tap("src.value", {.capacity = 5, .policy = QueuePolicy::Block});
  p.start();
  const bool ended = p.wait_for(10s);
  if (!ended) p.stop();
  CHECK(ended);
  CHECK(p.state() == Pipeline::State::Succeeded);
  CHECK(Recorder::get().at("rec").seqs == iota(0, 5));
  CHECK(read_all(*tap) == iota(0, 5));
  CHECK(p.stats().nodes.at(0).fired == 5);
}

TEST_CASE("pipeline: stop() ends a run held back by a block tap nobody reads" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(-1));
  auto tap = p.tap("src.value", {.capacity = 2, .policy = QueuePolicy::Block});
  p.start();
  CHECK_FALSE(p.wait_for(50ms));
  p.stop();
  CHECK(p.wait_for(10s));
  CHECK(p.state() == Pipeline::State::Succeeded);
  CHECK(Recorder::get().at("rec").closed);
  // Released, the tap kept the newest packets and counted what it dropped.
  CHECK(tap->offered() - tap->dropped() <= 2);
}

TEST_CASE("pipeline: a reader that closes its tap releases the producer" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(200));
  auto tap = p.tap("src.value", {.capacity = 1, .policy = QueuePolicy::Block});
  p.start();
  Packet packet;
  for (int i = 0; i < 3; ++i) {
    REQUIRE(tap->next(packet, 10s) == Tap::Status::Ok);
    CHECK(packet.seq() == i);
  }
  tap->close();
  CHECK(tap->next(packet, 0s) == Tap::Status::Ended);
  p.wait();
  CHECK(Recorder::get().at("rec").seqs == iota(0, 200));
  CHECK(tap->offered() == 200);
  CHECK(tap->dropped() == 197);
}

TEST_CASE("pipeline: a failing node ends the taps and wait() throws its error" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 100}}}},
                                    {{"id", "boom"}, {"type", "test.throw"}, {"params", {{"at", 3}}}},
                                    {{"id", "rec"}, {"type", "test.record"}}}),
                       json::array({{{"from", "src.value"}, {"to", "boom.in"}}, {{"from", "boom.out"}, {"to", "rec.in"}}}), 2);
  Pipeline p = pipeline(doc);
  auto tap = p.tap("boom.out", {.capacity = 100, .policy = QueuePolicy::Block});
  p.start();
  CHECK_THROWS_WITH_AS(p.wait(), "node 'boom' (test.throw) failed at seq 3: bad frame", Error);
  CHECK(p.state() == Pipeline::State::Failed);
  CHECK(p.error() == "node 'boom' (test.throw) failed at seq 3: bad frame");
  CHECK(read_all(*tap) == iota(0, 3));
}

TEST_CASE("pipeline: a tap shares the image and copies no pixel" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "src"}, {"type", "source.test_pattern"},
                                     {"params", {{"pattern", "noise"}, {"width", 32}, {"height", 24}, {"count", 10}}}},
                                    {{"id", "m"}, {"type", "test.mat_record"}}}),
                       json::array({{{"from", "src.image"}, {"to", "m.image"}}}), 2);
  Pipeline p = pipeline(doc);
  auto tap = p.tap("src.image", {.capacity = 16});  // room for all: nobody reads during the run
  p.run();
  std::vector<const void*> data;
  for (const Packet& packet : *tap) data.push_back(packet.get<cv::Mat>().data);
  CHECK(data == Recorder::get().at("m").data);
}

TEST_CASE("pipeline: bad taps and a bad graph say what is wrong" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(5));
  CHECK_THROWS_WITH_AS(p.tap("nope.value"), "no node 'nope' in test.json", Error);
  CHECK_THROWS_WITH_AS(p.tap("src.image"), "tap: node 'src' (source.counter) has no output 'image' (it has value)", Error);
  CHECK_THROWS_WITH_AS(p.tap("rec.out"), "tap: node 'rec' (test.record) has no output 'out' (it has none)", Error);
  CHECK_THROWS_WITH_AS(p.tap("src"), "tap: expected \"node.port\", got \"src\"", Error);
  CHECK_THROWS_WITH_AS(p.wait(), "wait: the pipeline was not started", Error);
  p.run();
  CHECK_THROWS_WITH_AS(p.tap("src.value"), "tap 'src.value': taps are attached before the run", Error);
  CHECK_THROWS_WITH_AS(p.run(), "a pipeline runs once; load the graph again to run it again", Error);
  CHECK_THROWS_AS(Pipeline::load("tests/runtime/no-such-graph.json", test_registry()), GraphError);
}

TEST_CASE("pipeline: stats snapshots while it runs" * doctest::timeout(30)) {
  Pipeline p = pipeline(counter_to_record(-1));
  p.start();
  std::int64_t fired = 0;
  while (fired < 100) {
    json j = p.stats().to_json();
    fired = j["nodes"]["rec"]["fired"].get<std::int64_t>();
    std::this_thread::sleep_for(1ms);
  }
  p.stop();
  p.wait();
  CHECK(p.stats().to_json()["nodes"]["rec"]["fired"].get<std::int64_t>() >= fired);
}

TEST_CASE("pipeline: stats snapshots give each edge queue's fill and capacity" * doctest::timeout(30)) {
  // src -> mid -> rec, and a block tap on mid that nobody reads yet: mid is held back, so
  // src fills the queue into mid and stops.
  Pipeline p = pipeline(graph_doc(
      json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 40}}}},
                   {{"id", "mid"}, {"type", "util.passthrough"}},
                   {{"id", "rec"}, {"type", "test.record"}}}),
      json::array({{{"from", "src.value"}, {"to", "mid.in"}, {"queue", {{"capacity", 3}}}},
                   {{"from", "mid.out"}, {"to", "rec.in"}}}),
      2));
  auto tap = p.tap("mid.out", {.capacity = 1, .policy = QueuePolicy::Block});
  p.start();
  auto into_mid = [&] {
    const json stats = p.stats().to_json();
    for (const json& e : stats["edges"])
      if (e["to"] == "mid.in") return e;
    return json();
  };
  while (into_mid()["queued"].get<int>() < 3) std::this_thread::sleep_for(1ms);
  CHECK_FALSE(p.wait_for(50ms));
  json held = into_mid();
  CHECK(held["queued"] == 3);
  CHECK(held["capacity"] == 3);
  CHECK(held["high_water"] == 3);
  CHECK(read_all(*tap) == iota(0, 40));
  p.wait();
  CHECK(into_mid()["queued"] == 0);
  CHECK(into_mid()["pushed"] == 40);
}

TEST_CASE("source.push: pushed values come out in order and end_stream ends the run" * doctest::timeout(30)) {
  Pipeline p = pipeline(push_to_record(2, "block"));
  p.start();
  for (std::int64_t i = 0; i < 200; ++i) REQUIRE(p.push<std::int64_t>("in", 10 * i) == PushResult::Pushed);
  p.end_stream("in");
  p.wait();
  Recorded r = Recorder::get().at("rec");
  CHECK(r.seqs == iota(0, 200));
  std::vector<std::int64_t> tens;
  for (std::int64_t i = 0; i < 200; ++i) tens.push_back(10 * i);
  CHECK(r.values == tens);
  CHECK(r.closed);
  CHECK(p.push<std::int64_t>("in", 1) == PushResult::Ended);
}

TEST_CASE("source.push: seqs and capture times as the application stamps them" * doctest::timeout(30)) {
  Pipeline p = pipeline(push_to_record(8, "block"));
  auto tap = p.tap("in.out", {.capacity = 8});
  p.open();
  CHECK(p.push("in", Packet::make<std::int64_t>(1, 5, 1234)) == PushResult::Pushed);
  CHECK(p.push("in", Packet::make<std::int64_t>(2, -1, 0)) == PushResult::Pushed);  // seq 6, now
  CHECK_THROWS_WITH_AS(p.push("in", Packet::make<std::int64_t>(3, 6, 0)),
                       "node 'in' (source.push): pushed seq 6 after seq 6 (seqs must increase)", Error);
  CHECK_THROWS_WITH_AS(p.push<double>("in", 1.5),
                       doctest::Contains("node 'in' (source.push): pushed a d, port type 'int' carries another C++ type"),
                       Error);
  CHECK_THROWS_WITH_AS(p.push<std::int64_t>("rec", 1),
                       "node 'rec' (test.record) is not fed from outside (push into a source.push node)", Error);
  p.end_stream("in");
  p.run();
  Packet a, b;
  REQUIRE(tap->next(a, 1s) == Tap::Status::Ok);
  REQUIRE(tap->next(b, 1s) == Tap::Status::Ok);
  CHECK(a.seq() == 5);
  CHECK(a.capture() == 1234);
  CHECK(b.seq() == 6);
  CHECK(b.capture() > 1234);
  CHECK(Recorder::get().at("rec").values == std::vector<std::int64_t>{1, 2});
}

TEST_CASE("source.push: a full block inbox makes push wait and then time out" * doctest::timeout(30)) {
  Pipeline p = pipeline(push_to_record(2, "block"));
  p.open();  // not running: nothing drains the inbox
  CHECK(p.push<std::int64_t>("in", 0, 0s) == PushResult::Pushed);
  CHECK(p.push<std::int64_t>("in", 1, 0s) == PushResult::Pushed);
  CHECK(p.push<std::int64_t>("in", 2, 20ms) == PushResult::Timeout);
  std::thread pusher([&] {
    CHECK(p.push<std::int64_t>("in", 3) == PushResult::Pushed);  // waits for the run to make room
    p.end_stream("in");
  });
  p.run();
  pusher.join();
  CHECK(Recorder::get().at("rec").values == std::vector<std::int64_t>{0, 1, 3});
  CHECK(p.stats().to_json()["nodes"]["in"]["dropped"] == 0);
}

TEST_CASE("source.push: drop_oldest and latest inboxes never wait and count their drops" * doctest::timeout(30)) {
  SUBCASE("drop_oldest") {
    Pipeline p = pipeline(push_to_record(3, "drop_oldest"));
    p.open();
    for (std::int64_t i = 0; i < 10; ++i) CHECK(p.push<std::int64_t>("in", i, 0s) == PushResult::Pushed);
    p.end_stream("in");
    p.run();
    CHECK(Recorder::get().at("rec").values == std::vector<std::int64_t>{7, 8, 9});
    CHECK(p.stats().to_json()["nodes"]["in"]["dropped"] == 7);
  }
  SUBCASE("latest") {
    Pipeline p = pipeline(push_to_record(4, "latest"));
    p.open();
    for (std::int64_t i = 0; i < 10; ++i) CHECK(p.push<std::int64_t>("in", i, 0s) == PushResult::Pushed);
    p.end_stream("in");
    p.run();
    CHECK(Recorder::get().at("rec").values == std::vector<std::int64_t>{9});
    CHECK(p.stats().to_json()["nodes"]["in"]["dropped"] == 9);
  }
}

TEST_CASE("source.push: stop() ends the stream and a waiting pusher returns Ended" * doctest::timeout(30)) {
  Pipeline p = pipeline(push_to_record(1, "block"));
  auto tap = p.tap("in.out", {.capacity = 1, .policy = QueuePolicy::Block});  // never read
  p.start();
  std::thread pusher([&] {
    PushResult last = PushResult::Pushed;
    for (std::int64_t i = 0; last == PushResult::Pushed; ++i) last = p.push<std::int64_t>("in", i);
    CHECK(last == PushResult::Ended);
  });
  while (tap->offered() < 1) std::this_thread::sleep_for(1ms);
  p.stop();
  pusher.join();
  CHECK(p.wait_for(10s));
  CHECK(p.state() == Pipeline::State::Succeeded);
  CHECK(Recorder::get().at("rec").closed);
}

TEST_CASE("source.push: images keep their pixels and a wrong format is refused at the push" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "cam"}, {"type", "source.push"}, {"params", {{"type", "image.bgr8"}}}},
                                    {{"id", "m"}, {"type", "test.mat_record"}}}),
                       json::array({{{"from", "cam.out"}, {"to", "m.image"}}}), 2);
  Pipeline p = pipeline(doc);
  p.start();
  std::vector<const void*> pushed;
  for (int i = 0; i < 5; ++i) {
    cv::Mat frame(24, 32, CV_8UC3, cv::Scalar(i, i, i));
    pushed.push_back(frame.data);
    CHECK(p.push("cam", frame) == PushResult::Pushed);
  }
  CHECK_THROWS_WITH_AS(p.push("cam", cv::Mat(24, 32, CV_8UC1)),
                       "node 'cam' (source.push): pushed a CV_8UC1 image, port type 'image.bgr8' needs CV_8UC3", Error);
  CHECK_THROWS_WITH_AS(p.push("cam", cv::Mat()), "node 'cam' (source.push): pushed an empty image", Error);
  p.end_stream("cam");
  p.wait();
  CHECK(Recorder::get().at("m").data == pushed);
}

TEST_CASE("source.push: a graph with a push source is valid and typed by its param" * doctest::timeout(30)) {
  json doc = graph_doc(json::array({{{"id", "cam"}, {"type", "source.push"}, {"params", {{"type", "int"}}}},
                                    {{"id", "m"}, {"type", "test.mat_record"}}}),
                       json::array({{{"from", "cam.out"}, {"to", "m.image"}}}), 2);
  CHECK_THROWS_WITH_AS(load(doc), doctest::Contains("type mismatch: cam.out gives 'int', m.image expects 'image.bgr8'"),
                       GraphError);
}

TEST_CASE("source.push: stop() ends a run whose full inbox waits behind a closed block tap" * doctest::timeout(30)) {
  Pipeline p = pipeline(push_to_record(1, "block"));
  auto tap = p.tap("in.out", {.capacity = 1, .policy = QueuePolicy::Block});  // never read
  p.start();
  CHECK(p.push<std::int64_t>("in", 0, 1s) == PushResult::Pushed);
  PushResult last = PushResult::Pushed;
  for (std::int64_t i = 1; i < 4 && last == PushResult::Pushed; ++i) last = p.push<std::int64_t>("in", i, 100ms);
  CHECK(last == PushResult::Timeout);
  tap->close();
  p.stop();
  CHECK(p.wait_for(10s));
  CHECK(p.state() == Pipeline::State::Succeeded);
  CHECK(Recorder::get().at("rec").closed);
}

}  // TEST_SUITE

TEST_CASE("stats: a histogram less its earlier snapshot holds only the window between them") {
  Histogram h;
  for (int i = 0; i < 90; ++i) h.add(1'000'000);  // 1 ms
  const Histogram earlier = h;
  for (int i = 0; i < 10; ++i) h.add(50'000'000);  // 50 ms
  CHECK(h.percentile_ms(0.5) == doctest::Approx(1).epsilon(0.02));
  h.subtract(earlier);
  CHECK(h.count() == 10);
  CHECK(h.percentile_ms(0.01) == doctest::Approx(50).epsilon(0.02));
  CHECK(h.mean_ms() == doctest::Approx(50));
}

// A sanitizer brings its own malloc (gcc says so by __SANITIZE_*__, clang by __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define MXR_OWN_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define MXR_OWN_MALLOC 1
#endif
#endif
#if defined(__GLIBC__) && !defined(MXR_OWN_MALLOC)
TEST_CASE("tune_heap_for_long_runs: glibc maps a block of 1 MiB and more even after a bigger one was freed") {
  // A freed mapped block raises glibc's threshold to its size, so a smaller block that no
  // free run of the heap can hold would grow the heap, where a long run's blocks of that
  // size fragmented it (runtime/heap.hpp). The block is bigger than all the heap has free,
  // whatever the tests before left there.
  const std::size_t size = std::max<std::size_t>(16 << 20, mallinfo2().fordblks + (1 << 20));
  void* volatile raise = std::malloc(size + (8 << 20));
  std::free(raise);
  mxr::tune_heap_for_long_runs();
  const std::size_t mapped = mallinfo2().hblkhd;
  void* volatile block = std::malloc(size);
  CHECK(mallinfo2().hblkhd >= mapped + size);
  std::free(block);
}

namespace {

// Pages in memory of the block at `address` (its interior: malloc keeps its own links at a
// free block's ends); `pages` receives how many it has.
int resident_pages(std::uintptr_t address, std::size_t size, int& pages) {
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const std::uintptr_t begin = (address + page) & ~(page - 1), end = (address + size - page) & ~(page - 1);
  pages = static_cast<int>((end - begin) / page);
  std::vector<unsigned char> in(pages);
  REQUIRE(mincore(reinterpret_cast<void*>(begin), end - begin, in.data()) == 0);
  return static_cast<int>(std::count_if(in.begin(), in.end(), [](unsigned char c) { return c & 1; }));
}

}  // namespace

TEST_CASE("HeapTrimmer: a freed block between live ones leaves memory at the next trim" * doctest::timeout(30)) {
  mxr::tune_heap_for_long_runs();  // 512 KiB blocks come from the heap, as a frame's temporaries do
  constexpr std::size_t kSize = 512 << 10;
  char* hole = static_cast<char*>(std::malloc(kSize));
  char* live = static_cast<char*>(std::malloc(kSize));  // keeps the hole off the heap's top
  REQUIRE((hole && live));
  std::memset(hole, 1, kSize);
  const auto address = reinterpret_cast<std::uintptr_t>(hole);
  int pages = 0;
  REQUIRE(resident_pages(address, kSize, pages) == pages);  // (which also keeps the memset)
  CHECK(pages > 100);
  std::free(hole);  // kept: it lies below a live block, and under the trim threshold
  CHECK(resident_pages(address, kSize, pages) == pages);
  {
    const mxr::HeapTrimmer trimmer(10ms);
    while (trimmer.trims() == 0) std::this_thread::sleep_for(5ms);
  }
  // A page or two may be back in use: the hole is the heap's only free run, so the small
  // blocks allocated since (the trimmer's thread state, this test's own) are cut from it.
  CHECK(resident_pages(address, kSize, pages) <= 2);
  std::free(live);
}
#endif
