#include "nodes/interact/collision.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_interact_nodes(Registry& registry) { registry.add<CollisionDetector>(); }

}  // namespace mxr
