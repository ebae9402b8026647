#include "nodes/marker/apriltag_node.hpp"
#include "nodes/marker/aruco_node.hpp"
#include "nodes/marker/draw.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_marker_nodes(Registry& registry) {
  registry.add<marker::AprilTagNode>();
  registry.add<marker::ArucoNode>();
  registry.add<marker::DrawNode>();
}

}  // namespace mxr
