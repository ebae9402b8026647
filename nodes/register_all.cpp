#include "nodes/register_all.hpp"

#include "nodes/types.hpp"

namespace mxr {

void register_all(Registry& registry) {
  register_vision_types(registry.port_types());
#define MXR_AREA(area) register_##area##_nodes(registry);
#include "nodes/areas.inc"
#undef MXR_AREA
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
