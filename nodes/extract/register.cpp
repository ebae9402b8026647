#include "nodes/extract/colour.hpp"
#include "nodes/extract/foreground.hpp"
#include "nodes/extract/shadow.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_extract_nodes(Registry& registry) {
  registry.add<ColourExtractor>();
  registry.add<ForegroundExtractor>();
  registry.add<ShadowSuppressor>();
}

}  // namespace mxr
