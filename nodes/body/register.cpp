#include "nodes/register_all.hpp"

namespace mxr {

void register_body_nodes(Registry& registry) { (void)registry; }

}  // namespace mxr
