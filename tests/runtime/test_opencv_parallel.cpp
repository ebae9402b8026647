// OpenCV's parallel loops within the partition (nodes/opencv_parallel.hpp): a partition of
// one thread runs every stripe on the firing's thread; a wider one runs every stripe once.
// Every test has a timeout: a hang is a failure. (In the scheduler suite: TSan runs it.)
#include <doctest/doctest.h>

#include <set>

#include "nodes/opencv_parallel.hpp"
#include "tests/runtime/graph_helpers.hpp"

using namespace mxr;
using namespace mxr::testing;

namespace {

json parallel_doc(int threads) {
  return graph_doc(json::array({{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 20}}}},
                                {{"id", "par"}, {"type", "test.parallel_for"}}}),
                   json::array({{{"from", "src.value"}, {"to", "par.in"}}}), threads);
}

}  // namespace

TEST_SUITE("scheduler") {

TEST_CASE("OpenCV loops in a partition of one thread run on that thread" * doctest::timeout(60)) {
  use_partition_parallel_for();
  run_doc(parallel_doc(1));
  const Recorded r = Recorder::get().at("par");
  REQUIRE(r.seqs.size() == 20);
  REQUIRE(r.threads.size() == 20 * 65);
  for (std::size_t f = 0; f < r.seqs.size(); ++f)
    for (std::size_t i = 1; i <= 64; ++i) CHECK(r.threads[f * 65 + i] == r.threads[f * 65]);
  CHECK(this_thread_partition_threads() == 0);  // outside a run
}

TEST_CASE("OpenCV loops in a wider partition run every stripe once" * doctest::timeout(60)) {
  use_partition_parallel_for();
  run_doc(parallel_doc(2));
  const Recorded r = Recorder::get().at("par");
  REQUIRE(r.seqs.size() == 20);
  REQUIRE(r.threads.size() == 20 * 65);
  std::set<std::thread::id> seen;
  for (std::size_t f = 0; f < r.seqs.size(); ++f)
    for (std::size_t i = 1; i <= 64; ++i) {
      CHECK(r.threads[f * 65 + i] != std::thread::id());  // the stripe ran
      seen.insert(r.threads[f * 65 + i]);
    }
  MESSAGE("stripes ran on " << seen.size() << " threads");
}

}  // TEST_SUITE
