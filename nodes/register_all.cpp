#include "nodes/register_all.hpp"

#include "nodes/types.hpp"

namespace mxr {

void register_all(Registry& registry) {
  register_vision_types(registry.port_types());
  register_io_nodes(registry);
  register_util_nodes(registry);
  register_extract_nodes(registry);
  register_body_nodes(registry);
  register_stereo_nodes(registry);
  register_marker_nodes(registry);
  register_interact_nodes(registry);
  register_eval_nodes(registry);
  register_render_nodes(registry);
}

const Registry& builtin_registry() {
  static const Registry registry = [] {
    Registry r;
    register_all(r);
    return r;
  }();
  return registry;
}

}  // namespace mxr
