#include "nodes/body/bounding.hpp"
#include "nodes/body/sphere.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_body_nodes(Registry& registry) {
  registry.add<BoundingBox>();
  registry.add<BoundingEllipse>();
  registry.add<BoundingSphere>();
}

}  // namespace mxr
