// The node contract: one static spec per node type, and open / process / close.
//
// Writing a node (read this, then a node of the same shape in nodes/<area>/):
//
//   // mask.not: inverts a mask.  inputs: mask (mask)  outputs: mask (mask)
//   class Invert : public mxr::NodeBase<Invert> {
//    public:
//     static constexpr mxr::In<cv::Mat> kIn{0, "mask"};
//     static constexpr mxr::Out<cv::Mat> kOut{0, "mask"};
//     static inline const Param<int> kBorder{"border"};
//     static mxr::NodeSpec spec() {
//       return mxr::NodeSpec("mask.not", "Inverts a mask")
//           .input(kIn, "mask", "mask to invert")
//           .output(kOut, "mask", "inverted mask")
//           .param(kBorder, 0, "pixels left untouched at the edge").range(0, 64).unit("px");
//     }
//     void open(const mxr::Params& p, mxr::OpenContext&) override { border_ = p.get(kBorder); }
//     void process(mxr::Context& ctx) override {
//       const cv::Mat& in = ctx.in(kIn);
//       cv::Mat out = pool_.acquire(in.size(), CV_8UC1);  // no allocation in steady state
//       invert(in, border_, out);                         // the algorithm: a free function
//       ctx.emit(kOut, std::move(out));
//     }
//    private:
//     mxr::MatPool pool_;  // nodes/types.hpp
//     int border_ = 0;
//   };
//
// - Ports and params are typed handles, each name written once. Port handles carry their
//   index in the spec (checked when the spec is built); param handles are `static inline
//   const Param<T>` members (params.hpp: int, double, bool, std::string, InputPath,
//   OutputPath, vectors, json, or an enum with its names), and the registry refuses a
//   class whose handles and spec differ. Rules that span params go in the spec
//   (`.rule(kP2, "p2 > p1", fn)`), so the loader reports them with file:line:col.
// - open(params, ctx) does the slow things once (allocate, build maps, load files) and may
//   throw mxr::Error; process(ctx) runs once per firing with synchronized inputs; close(ctx)
//   runs once at end of stream and may still emit. A node never runs two firings at once,
//   so it needs no locks of its own.
// - No allocation in steady state: output images come from a MatPool (a pooled cv::Mat is
//   reused once every packet holding it is gone), scratch buffers are members.
// - Errors: throw mxr::Error with what is wrong and the values (`expected CV_8UC1, got
//   CV_8UC3`); the runtime adds the node id, type and seq. Messages for the user go through
//   ctx.log() (spdlog, a logger named by the node id); a warning that could repeat every frame
//   is a WarnOnce (runtime/log.hpp): logged once, counted, the count logged at close.
// - Test a node with NodeRunner (runtime/node_runner.hpp) on synthetic frames, and its
//   algorithm without the runtime.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/fwd.h>

#include "runtime/packet.hpp"
#include "runtime/params.hpp"

namespace mxr {

// Typed port handles. `index` is the port's position in the spec (checked when the
// spec is built), `name` its name in graph files ("node.port").
template <class T>
struct In {
  int index;
  const char* name;
};
template <class T>
struct Out {
  int index;
  const char* name;
};

enum class Sync {
  Seq,     // fire when every Seq input holds a packet of the same seq (stale ones dropped)
  Latest,  // use the newest packet received so far; never waits for this input
};

struct PortSpec {
  std::string name;
  std::string type;  // a registered port type name, or "any"
  std::string doc;
  bool required = true;
  Sync sync = Sync::Seq;
  std::type_index cpp_type = typeid(void);  // Packet for "any": the port takes any packet
  // Outputs whose type a param picks (source.images "format": "gray8" -> image.gray8).
  std::string type_param;
  std::map<std::string, std::string> type_by_value;
};

struct NodeSpec {
  std::string type;  // "area.name"
  std::string doc;
  std::vector<PortSpec> inputs;
  std::vector<PortSpec> outputs;
  std::vector<ParamSpec> params;
  std::vector<ParamRule> rules;
  bool delay = false;  // may close a cycle (util.delay)

  NodeSpec() = default;
  NodeSpec(std::string type_name, std::string one_line_doc)
      : type(std::move(type_name)), doc(std::move(one_line_doc)) {}

  bool is_source() const { return inputs.empty(); }
  bool is_sink() const { return outputs.empty(); }

  template <class T>
  NodeSpec& input(In<T> port, std::string port_type, std::string port_doc) {
    return add_input(port.index, port.name, std::move(port_type), std::move(port_doc), true,
                     Sync::Seq, typeid(T));
  }
  template <class T>
  NodeSpec& optional_input(In<T> port, std::string port_type, std::string port_doc) {
    return add_input(port.index, port.name, std::move(port_type), std::move(port_doc), false,
                     Sync::Seq, typeid(T));
  }
  template <class T>
  NodeSpec& latest_input(In<T> port, std::string port_type, std::string port_doc) {
    return add_input(port.index, port.name, std::move(port_type), std::move(port_doc), false,
                     Sync::Latest, typeid(T));
  }
  template <class T>
  NodeSpec& output(Out<T> port, std::string port_type, std::string port_doc) {
    return add_output(port.index, port.name, std::move(port_type), std::move(port_doc),
                      typeid(T));
  }
  // An output whose port type follows an Enum param: {param value -> port type}. The
  // param must be declared before this output.
  template <class T>
  NodeSpec& output_typed_by(Out<T> port, const ParamHandleBase& param,
                            std::map<std::string, std::string> types, std::string port_doc) {
    add_output(port.index, port.name, "", std::move(port_doc), typeid(T));
    return type_output_by(param.name(), std::move(types));
  }

  // Params, by their typed handles. Modifiers after a param apply to it:
  // .param(kHue, 60, "hue").range(0, 179).unit("deg").
  template <class N, class T>
  NodeSpec& param(const ParamHandle<N, T>& handle, ParamValue<T> default_value, std::string param_doc) {
    add_param(handle, to_param_json(handle, default_value), std::move(param_doc));
    if constexpr (std::is_enum_v<T>) choices(handle.choice_names());
    return *this;
  }
  template <class N, class T>
  NodeSpec& required(const ParamHandle<N, T>& handle, std::string param_doc) {
    add_param(handle, json(), std::move(param_doc));
    if constexpr (std::is_enum_v<T>) choices(handle.choice_names());
    return *this;
  }
  // A param without a handle, for node types whose spec is built at run time (bindings).
  NodeSpec& param(std::string name, ParamKind kind, json default_value, std::string param_doc);
  NodeSpec& range(std::optional<double> min, std::optional<double> max);
  NodeSpec& choices(std::vector<std::string> values);  // makes a string param an Enum
  NodeSpec& unit(std::string unit_name);
  NodeSpec& check(std::function<std::string(const json&)> rule);
  // A rule across params, reported at `param`; `what` says what it demands.
  NodeSpec& rule(const ParamHandleBase& param, std::string what, std::function<std::string(const Params&)> check);
  // A rule about the params as a whole ("a camera file or fx / fy, not both").
  NodeSpec& rule(std::string what, std::function<std::string(const Params&)> check);
  NodeSpec& is_delay() {
    delay = true;
    return *this;
  }

  const PortSpec* find_input(const std::string& name) const;
  const PortSpec* find_output(const std::string& name) const;
  const ParamSpec* find_param(const std::string& name) const;
  json describe() const;  // the `graphrun describe --json` object

 private:
  NodeSpec& add_input(int index, const char* name, std::string port_type, std::string port_doc,
                      bool required, Sync sync, std::type_index cpp);
  NodeSpec& add_output(int index, const char* name, std::string port_type, std::string port_doc,
                       std::type_index cpp);
  NodeSpec& type_output_by(const std::string& param_name, std::map<std::string, std::string> types);
  NodeSpec& add_param(const ParamHandleBase& handle, json default_value, std::string param_doc);
  template <class N, class T>
  static json to_param_json(const ParamHandle<N, T>& handle, const ParamValue<T>& value) {
    if constexpr (std::is_enum_v<T>) return handle.name_of(value);
    else return json(value);
  }
  ParamSpec& last_param();
};

// What open() may use besides its params.
class OpenContext {
 public:
  virtual ~OpenContext() = default;
  virtual const std::string& node_id() const = 0;
  // This node's logger (named by its id); runtime/log.hpp.
  virtual spdlog::logger& log() const = 0;
  // Sources: fire at most `fps` times a second (0 = as fast as the graph runs).
  virtual void set_fps(double fps) = 0;
  // Sources: how many packets the stream holds, when known (for the progress bar; without
  // it, end_after's count).
  virtual void set_length(std::int64_t frames) = 0;
  // Sources: the stream ends after `packets` packets (-1: when the node ends it). The
  // runtime closes the source then without calling it again: a call that would only find
  // the end could be held back for ever by a full `block` queue already holding the stream.
  virtual void end_after(std::int64_t packets) = 0;
  // The port type that flows into input `index` as the graph resolved it ("" when the
  // input is unconnected), and the registry entry of a port type (nullptr if unknown):
  // for nodes with `any` inputs (sink.jsonl, sink.image).
  virtual std::string input_type(int index) const = 0;
  virtual const PortType* port_type(const std::string& name) const = 0;
};

// What process() and close() see: this firing's inputs and a place to put outputs.
class Context {
 public:
  virtual ~Context() = default;

  // The firing's seq and capture time: the synchronized inputs', or for a source the
  // index and time of this firing.
  virtual std::int64_t seq() const = 0;
  virtual Nanos capture() const = 0;
  // This node's logger (named by its id); runtime/log.hpp.
  virtual spdlog::logger& log() const = 0;

  // The packet on input `index`, or nullptr when there is none (an optional input left
  // unconnected, a Latest input that has not received anything yet, or close()).
  virtual const Packet* packet(int index) const = 0;
  virtual void emit_packet(int index, Packet packet) = 0;
  // Whether anything reads output `index` in this run (an edge or a tap), so that a node
  // may leave out the work of an output no one reads; what it emits there is dropped.
  virtual bool output_connected(int index) const = 0;
  // A source: its stream has ended; no further firings. Any other node (a render window
  // that was closed): the run should end, so every source ends and the graph drains.
  virtual void end_of_stream() = 0;

  template <class T>
  const T* get(In<T> port) const {
    const Packet* p = packet(port.index);
    return p ? &p->get<T>() : nullptr;
  }
  template <class T>
  const T& in(In<T> port) const {
    const Packet* p = packet(port.index);
    if (p == nullptr) throw Error(std::string("input '") + port.name + "' has no packet");
    return p->get<T>();
  }
  template <class T>
  bool connected(Out<T> port) const {
    return output_connected(port.index);
  }
  template <class T>
  void emit(Out<T> port, T value) {
    emit_packet(port.index, Packet::make<T>(std::move(value), seq(), capture()));
  }
  // `any` ports carry packets as they are.
  const Packet* get(In<Packet> port) const { return packet(port.index); }
  void emit(Out<Packet> port, Packet p) { emit_packet(port.index, std::move(p)); }
};

class Node {
 public:
  virtual ~Node() = default;
  virtual void open(const Params& params, OpenContext& ctx) {
    (void)params;
    (void)ctx;
  }
  virtual void process(Context& ctx) = 0;
  virtual void close(Context& ctx) { (void)ctx; }
};

// The base of a node class with params: `Param<T>` declares a handle of this class.
template <class Self>
class NodeBase : public Node {
 public:
  template <class T>
  using Param = ParamHandle<Self, T>;
};

}  // namespace mxr
