#include "nodes/register_all.hpp"

namespace mxr {

void register_extract_nodes(Registry& registry) { (void)registry; }

}  // namespace mxr
