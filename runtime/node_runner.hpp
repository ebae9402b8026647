// NodeRunner: one node built from a JSON params snippet, packets pushed by hand, and
// every output port read back. The params go through the loader's own checks.
//
//   mxr::NodeRunner r(mxr::builtin_registry(), "extract.colour", {{"h_min", 100}});
//   r.push("image", frame, 1);
//   r.run();
//   cv::Mat mask = r.output<cv::Mat>("mask", 0);
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/registry.hpp"

namespace mxr {

class NodeRunner {
 public:
  // Throws mxr::Error with every param problem when `params` is invalid, or what
  // open() threw. The node is opened as in a graph whose edges reach its required
  // inputs and the optional ones named in `connected` (OpenContext::input_type is ""
  // for the others, as for an input a graph leaves unconnected).
  NodeRunner(const Registry& registry, const std::string& type, const json& params = json::object(),
             const std::vector<std::string>& connected = {});
  ~NodeRunner();

  void push(const std::string& input, Packet packet);
  template <class T>
  void push(const std::string& input, T value, std::int64_t seq) {
    push(input, Packet::make<T>(std::move(value), seq, seq));
  }

  // Inputs: fires once for every seq, ascending, at which each Seq input the test pushed
  // to holds a packet; Latest inputs see the newest packet pushed with seq <= that seq.
  // Sources: fires `source_firings` times or until the source ends its stream.
  void run(int source_firings = 1);
  // End of stream: runs close(), which may still emit.
  void close();

  int fired() const { return fired_; }
  bool ended() const { return ended_; }
  const std::vector<Packet>& outputs(const std::string& port) const;
  template <class T>
  const T& output(const std::string& port, std::size_t i) const {
    const auto& packets = outputs(port);
    if (i >= packets.size())
      throw Error("output '" + port + "' has " + std::to_string(packets.size()) +
                  " packets, asked for #" + std::to_string(i));
    return packets[i].get<T>();
  }

  double fps() const { return fps_; }
  std::int64_t length() const { return length_ >= 0 ? length_ : end_after_; }  // as the progress bar takes it

 private:
  class Ctx;
  const Registry& registry_;
  const NodeType* type_;
  std::shared_ptr<spdlog::logger> log_;
  std::unique_ptr<Node> node_;
  std::vector<bool> connected_;               // per input
  std::vector<std::vector<Packet>> pushed_;   // per input, in push order
  std::vector<std::vector<Packet>> outputs_;  // per output
  std::int64_t next_source_seq_ = 0;
  int fired_ = 0;
  bool ended_ = false, closed_ = false;
  double fps_ = 0;
  std::int64_t length_ = -1, end_after_ = -1;
};

}  // namespace mxr
