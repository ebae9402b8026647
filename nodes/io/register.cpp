#include "nodes/io/nodes.hpp"
#include "nodes/io/v4l2.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_io_nodes(Registry& registry) {
  register_io_sources(registry);
  register_io_sinks(registry);
  v4l2::register_v4l2_source(registry);
  register_io_push(registry);
}

}  // namespace mxr
