// source.push: a source fed by the application (mxr::Pipeline::push, Python's g.push):
// frames from a callback, a ROS topic, a file the application reads itself.
//
//   output  out   the port type named by `type`
//   params  type      the port type pushed (image.bgr8, mask, markers, ...)
//           capacity  inbox size (ignored by `latest`, a mailbox of one)
//           policy    block: push() waits for room; drop_oldest / latest: push() never
//                     waits, the oldest waiting packet is dropped (counted)
//
// The stream ends when the application calls end_stream() or the run stops.
#include <map>

#include "nodes/io/nodes.hpp"
#include "nodes/types.hpp"
#include "runtime/feed.hpp"

namespace mxr {
namespace {

// The cv::Mat format each image-like port type stands for (nodes/types.hpp).
std::vector<int> mat_formats(const std::string& port_type) {
  if (port_type == "image.bgr8") return {CV_8UC3};
  if (port_type == "image.gray8" || port_type == "mask") return {CV_8UC1};
  if (port_type == "image") return {CV_8UC1, CV_8UC3};
  if (port_type == "disparity" || port_type == "depth") return {CV_32FC1};
  if (port_type == "points3d") return {CV_32FC3};
  return {};
}

const std::vector<std::string> kPushable = {"image.bgr8", "image.gray8", "image",   "mask",
                                            "disparity",  "depth",       "points3d", "rig",
                                            "blobs2d",    "spheres3d",   "markers",  "events",
                                            "int",        "scalar"};

class Push : public NodeBase<Push> {
 public:
  static constexpr Out<Packet> kOut{0, "out"};
  static inline const Param<std::string> kType{"type"};
  static inline const Param<int> kCapacity{"capacity"};
  static inline const Param<QueuePolicy> kPolicy{"policy", {{"block", QueuePolicy::Block},
                                                            {"drop_oldest", QueuePolicy::DropOldest},
                                                            {"latest", QueuePolicy::Latest}}};
  static NodeSpec spec() {
    std::map<std::string, std::string> types;
    for (const auto& t : kPushable) types[t] = t;
    NodeSpec s("source.push", "A source fed by the application: packets pushed through the embedding API");
    s.param(kType, "image.bgr8", "the port type of what is pushed")
        .choices(kPushable)
        .output_typed_by(kOut, kType, types, "the packets pushed, in push order")
        .param(kCapacity, kDefaultQueueCapacity, "packets waiting to be emitted; `latest` holds one")
        .range(1, 1 << 16)
        .param(kPolicy, QueuePolicy::Block, "when the inbox is full: block = push waits, "
                                            "drop_oldest / latest = the oldest waiting packet is dropped");
    return s;
  }

  void open(const Params& p, OpenContext& ctx) override {
    const std::string type = p.get(kType);
    const PortType* port = ctx.port_type(type);
    if (!port) throw Error("port type '" + type + "' is not registered");
    QueueSpec inbox{p.get(kCapacity), p.get(kPolicy)};
    auto* feed = dynamic_cast<FeedOpenContext*>(&ctx);
    if (!feed) throw Error("this runner does not feed sources from outside (run the graph through mxr::Pipeline)");
    feed->set_inbox(inbox, [type, cpp = port->cpp_type, formats = mat_formats(type)](const Packet& packet) -> std::string {
      if (packet.type() != cpp) return "pushed a " + std::string(packet.type().name()) + ", port type '" + type + "' carries another C++ type";
      if (formats.empty()) return "";
      const cv::Mat& m = packet.get<cv::Mat>();
      if (m.empty()) return "pushed an empty image";
      for (int f : formats)
        if (m.type() == f) return "";
      return "pushed a " + cv::typeToString(m.type()) + " image, port type '" + type + "' needs " +
             cv::typeToString(formats.front()) + (formats.size() > 1 ? " or " + cv::typeToString(formats.back()) : "");
    });
  }

  void process(Context& ctx) override {
    const auto* feed = dynamic_cast<const FeedContext*>(&ctx);
    const Packet* p = feed ? feed->pushed() : nullptr;
    if (!p) throw Error("fired without a pushed packet (a bug in the runner)");
    ctx.emit(kOut, *p);
  }
};

}  // namespace

void register_io_push(Registry& registry) { registry.add<Push>(); }

}  // namespace mxr
