#include "nodes/calib/marker_depth.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_calib_nodes(Registry& registry) { registry.add<calib::MarkerDepthNode>(); }

}  // namespace mxr
