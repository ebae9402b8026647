#include "nodes/eval/disparity_metrics.hpp"
#include "nodes/eval/mask_metrics.hpp"
#include "nodes/register_all.hpp"

namespace mxr {

void register_eval_nodes(Registry& registry) {
  registry.add<MaskEvaluator>();
  registry.add<DisparityEvaluator>();
}

}  // namespace mxr
