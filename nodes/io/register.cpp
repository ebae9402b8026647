#include "nodes/io/nodes.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_io_nodes(Registry& registry) {
  register_io_sources(registry);
  register_io_sinks(registry);
}

}  // namespace mxr
