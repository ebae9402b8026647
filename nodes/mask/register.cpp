#include "nodes/mask/mask_ops.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_mask_nodes(Registry& registry) {
  registry.add<MaskAnd>();
  registry.add<MaskOr>();
  registry.add<MaskNot>();
  registry.add<MaskInRange>();
}

}  // namespace mxr
