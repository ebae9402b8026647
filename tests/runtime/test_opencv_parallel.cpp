// OpenCV's parallel loops within the partition (nodes/opencv_parallel.hpp): a partition of
// one thread runs every stripe on the firing's thread; a wider one runs every stripe.
// Every test has a timeout: a hang is a failure. (In the scheduler suite: TSan runs it.)
#include <doctest/doctest.h>

#include <set>

#include "nodes/opencv_parallel.hpp"
#include "tests/runtime/graph_helpers.hpp"

using namespace mxr;
using namespace mxr::testing;

namespace {

constexpr int kFirings = 20, kStripes = 64;  // as test.parallel_for records them

// What test.parallel_for recorded in a partition of `threads`, through mxr's backend:
// per firing, its thread, then each stripe's.
Recorded run_parallel_for(int threads) {
  use_partition_parallel_for();
  run_doc(graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", kFirings}}}},
                                 {{"id", "par"}, {"type", "test.parallel_for"}}}),
                    json::array({{{"from", "src.value"}, {"to", "par.in"}}}), threads));
  Recorded r = Recorder::get().at("par");
  REQUIRE(r.seqs.size() == kFirings);
  REQUIRE(r.threads.size() == kFirings * (kStripes + 1));
  return r;
}

}  // namespace

TEST_SUITE("scheduler") {

TEST_CASE("OpenCV loops in a partition of one thread run on that thread" * doctest::timeout(60)) {
  const Recorded r = run_parallel_for(1);
  for (std::size_t f = 0; f < kFirings; ++f)
    for (std::size_t i = 1; i <= kStripes; ++i) CHECK(r.threads[f * (kStripes + 1) + i] == r.threads[f * (kStripes + 1)]);
  CHECK(this_thread_partition_threads() == 0);  // outside a run
}

TEST_CASE("OpenCV loops in a wider partition run every stripe" * doctest::timeout(60)) {
  const Recorded r = run_parallel_for(2);
  std::set<std::thread::id> seen;
  for (std::size_t f = 0; f < kFirings; ++f)
    for (std::size_t i = 1; i <= kStripes; ++i) {
      const std::thread::id stripe = r.threads[f * (kStripes + 1) + i];
      CHECK(stripe != std::thread::id());  // it ran
      seen.insert(stripe);
    }
  MESSAGE("stripes ran on " << seen.size() << " threads");
}

}  // TEST_SUITE
