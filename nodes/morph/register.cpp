#include "nodes/morph/morph.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_morph_nodes(Registry& registry) {
  registry.add<Erode>();
  registry.add<Dilate>();
  registry.add<Opening>();
  registry.add<Closing>();
}

}  // namespace mxr
