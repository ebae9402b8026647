#include "nodes/register_all.hpp"

namespace mxr {

void register_interact_nodes(Registry& registry) { (void)registry; }

}  // namespace mxr
