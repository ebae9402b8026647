#include "nodes/extract/colour.hpp"
#include "nodes/extract/foreground.hpp"
#include "nodes/extract/mask_ops.hpp"
#include "nodes/extract/morph.hpp"
#include "nodes/extract/shadow.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_extract_nodes(Registry& registry) {
  registry.add<ColourExtractor>();
  registry.add<ForegroundExtractor>();
  registry.add<ShadowSuppressor>();
  registry.add<Erode>();
  registry.add<Dilate>();
  registry.add<Opening>();
  registry.add<Closing>();
  registry.add<MaskAnd>();
  registry.add<MaskOr>();
  registry.add<MaskNot>();
  registry.add<MaskInRange>();
}

}  // namespace mxr
