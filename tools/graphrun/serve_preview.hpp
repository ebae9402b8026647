// What the editor's preview panel shows of one packet: images as JPEG (float maps such as
// disparity and depth colourised over their finite range), other values as the JSON their
// port type writes (what sink.jsonl writes).
#pragma once

#include <string>

#include "runtime/packet.hpp"
#include "runtime/port_types.hpp"

namespace mxr::serve {

struct PreviewBody {
  std::string content_type;  // "image/jpeg" or "application/json"
  std::string bytes;
};

// `type` is the port type flowing out of the port (nullptr when unknown).
PreviewBody preview_body(const Packet& packet, const PortType* type);

}  // namespace mxr::serve
