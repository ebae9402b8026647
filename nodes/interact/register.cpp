#include "nodes/interact/collision.hpp"
#include "nodes/interact/menu_hit.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_interact_nodes(Registry& registry) {
  registry.add<CollisionDetector>();
  registry.add<MenuDepth>();
  registry.add<MenuHit>();
}

}  // namespace mxr
