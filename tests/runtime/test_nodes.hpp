// Node types that exist only for the runtime tests: deterministic producers, a join,
// recorders, and nodes that fail on purpose.
#pragma once

#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "runtime/registry.hpp"

namespace mxr::testing {

// What recorder nodes saw, by node id; read after the run.
struct Recorded {
  std::vector<std::int64_t> seqs;
  std::vector<std::int64_t> values;
  std::vector<const void*> data;  // cv::Mat data pointers (test.mat_recorder)
  std::vector<std::thread::id> threads;
  std::thread::id opened_on;  // test.record
  bool closed = false;
  // test.slow: when each firing ran.
  std::vector<std::pair<std::chrono::steady_clock::time_point, std::chrono::steady_clock::time_point>> spans;
  // test.probe*: lifecycle counts and broken scheduler promises, for the random graphs.
  int opens = 0, closes = 0;
  std::vector<std::string> violations;
};

class Recorder {
 public:
  static Recorder& get();
  void clear();
  Recorded at(const std::string& id);
  void with(const std::string& id, const std::function<void(Recorded&)>& f);

 private:
  std::mutex mutex_;
  std::map<std::string, Recorded> by_id_;
};

// The runtime's own types, io and util nodes, and the test nodes.
const Registry& test_registry();

}  // namespace mxr::testing
