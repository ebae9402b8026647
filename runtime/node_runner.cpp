#include "runtime/node_runner.hpp"

#include <algorithm>
#include <limits>
#include <set>

#include "runtime/graph.hpp"
#include "runtime/log.hpp"

namespace mxr {

class NodeRunner::Ctx final : public Context, public OpenContext {
 public:
  explicit Ctx(NodeRunner& r) : r_(r) {}
  // OpenContext
  const std::string& node_id() const override { return id_; }
  spdlog::logger& log() const override { return *r_.log_; }
  void set_fps(double fps) override { r_.fps_ = fps; }
  void set_length(std::int64_t frames) override { r_.length_ = frames; }
  void end_after(std::int64_t packets) override { r_.end_after_ = packets; }
  std::string input_type(int index) const override {
    const auto& ins = r_.type_->spec.inputs;
    return index >= 0 && index < static_cast<int>(ins.size()) && r_.connected_[index] ? ins[index].type : "";
  }
  const PortType* port_type(const std::string& name) const override {
    return r_.registry_.port_types().find(name);
  }
  // Context
  std::int64_t seq() const override { return seq_; }
  Nanos capture() const override { return capture_; }
  const Packet* packet(int index) const override {
    if (index < 0 || index >= static_cast<int>(inputs_.size()) || inputs_[index].empty()) return nullptr;
    return &inputs_[index];
  }
  void emit_packet(int index, Packet packet) override {
    const auto& outs = r_.type_->spec.outputs;
    if (index < 0 || index >= static_cast<int>(outs.size()))
      throw Error("emit on output #" + std::to_string(index) + ", which does not exist");
    if (packet.empty()) throw Error("output '" + outs[index].name + "' was given an empty packet");
    if (outs[index].cpp_type != typeid(Packet) && packet.type() != outs[index].cpp_type)
      throw Error("output '" + outs[index].name + "' (" + outs[index].type + ") was given a " + packet.type().name());
    r_.outputs_[index].push_back(std::move(packet));
  }
  // The runner keeps every output for the test to read.
  bool output_connected(int index) const override {
    return index >= 0 && index < static_cast<int>(r_.type_->spec.outputs.size());
  }
  void end_of_stream() override { r_.ended_ = true; }

  std::string id_ = "node";
  std::int64_t seq_ = 0;
  Nanos capture_ = 0;
  std::vector<Packet> inputs_;

 private:
  NodeRunner& r_;
};

NodeRunner::NodeRunner(const Registry& registry, const std::string& type, const json& params,
                       const std::vector<std::string>& connected)
    : registry_(registry), type_(registry.find(type)), log_(make_logger(type)) {
  if (!type_) throw Error("unknown node type '" + type + "'");
  const auto& ins = type_->spec.inputs;
  for (const PortSpec& in : ins) connected_.push_back(in.required);
  for (const std::string& name : connected) {
    auto it = std::find_if(ins.begin(), ins.end(), [&](const PortSpec& in) { return in.name == name; });
    if (it == ins.end()) throw Error(type + " has no input '" + name + "' to connect");
    connected_[static_cast<std::size_t>(it - ins.begin())] = true;
  }
  std::vector<Diagnostic> problems;
  Params p = validate_params(type_->spec, params, "/params", problems);
  if (!problems.empty()) {
    std::string msg = type + ":";
    for (const auto& d : problems) msg += " " + d.pointer + ": " + d.message + ";";
    msg.pop_back();
    throw Error(msg);
  }
  pushed_.resize(type_->spec.inputs.size());
  outputs_.resize(type_->spec.outputs.size());
  node_ = type_->make();
  Ctx ctx(*this);
  node_->open(p, ctx);
}

NodeRunner::~NodeRunner() = default;

void NodeRunner::push(const std::string& input, Packet packet) {
  const auto& ins = type_->spec.inputs;
  for (std::size_t i = 0; i < ins.size(); ++i)
    if (ins[i].name == input) return pushed_[i].push_back(std::move(packet));
  throw Error(type_->spec.type + " has no input '" + input + "'");
}

void NodeRunner::run(int source_firings) {
  if (closed_) throw Error("run() after close()");
  Ctx ctx(*this);
  const auto& ins = type_->spec.inputs;
  if (ins.empty()) {
    for (int i = 0; i < source_firings && !ended_; ++i) {
      if (end_after_ >= 0 && next_source_seq_ >= end_after_) {
        ended_ = true;
        break;
      }
      ctx.seq_ = next_source_seq_;
      ctx.capture_ = next_source_seq_;
      std::size_t before = 0;
      for (const auto& o : outputs_) before += o.size();
      node_->process(ctx);
      ++fired_;
      std::size_t after = 0;
      for (const auto& o : outputs_) after += o.size();
      if (after > before) ++next_source_seq_;
    }
    return;
  }
  // The seqs at which every Seq input that was pushed to holds a packet.
  std::vector<std::size_t> seq_ports;
  for (std::size_t i = 0; i < ins.size(); ++i)
    if (ins[i].sync == Sync::Seq && !pushed_[i].empty()) seq_ports.push_back(i);
  std::set<std::int64_t> seqs;
  if (seq_ports.empty()) {
    for (const auto& port : pushed_)
      for (const Packet& p : port) seqs.insert(p.seq());
  } else {
    for (const Packet& p : pushed_[seq_ports[0]]) seqs.insert(p.seq());
    for (std::size_t k = 1; k < seq_ports.size(); ++k) {
      std::set<std::int64_t> here;
      for (const Packet& p : pushed_[seq_ports[k]])
        if (seqs.count(p.seq())) here.insert(p.seq());
      seqs = std::move(here);
    }
  }
  for (std::int64_t seq : seqs) {
    ctx.inputs_.assign(ins.size(), Packet());
    ctx.seq_ = seq;
    Nanos oldest = std::numeric_limits<Nanos>::max();
    for (std::size_t i = 0; i < ins.size(); ++i) {
      const Packet* best = nullptr;
      for (const Packet& p : pushed_[i]) {
        bool fits = ins[i].sync == Sync::Seq ? p.seq() == seq : p.seq() <= seq;
        if (fits && (!best || p.seq() >= best->seq())) best = &p;
      }
      if (best) {
        ctx.inputs_[i] = *best;
        oldest = std::min(oldest, best->capture());
      }
    }
    ctx.capture_ = oldest;  // as in the scheduler: the oldest input's capture
    node_->process(ctx);
    ++fired_;
  }
  for (auto& port : pushed_) port.clear();
}

void NodeRunner::close() {
  if (closed_) return;
  closed_ = true;
  Ctx ctx(*this);
  ctx.inputs_.assign(type_->spec.inputs.size(), Packet());
  node_->close(ctx);
}

const std::vector<Packet>& NodeRunner::outputs(const std::string& port) const {
  const auto& outs = type_->spec.outputs;
  for (std::size_t i = 0; i < outs.size(); ++i)
    if (outs[i].name == port) return outputs_[i];
  throw Error(type_->spec.type + " has no output '" + port + "'");
}

}  // namespace mxr
