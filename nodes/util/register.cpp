#include "nodes/register_all.hpp"

namespace mxr {

void register_util_nodes(Registry& registry) { (void)registry; }

}  // namespace mxr
