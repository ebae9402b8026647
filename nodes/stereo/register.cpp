#include "nodes/register_all.hpp"
#include "nodes/stereo/nodes.hpp"
#include "nodes/stereo/pair_nodes.hpp"

namespace mxr {

void register_stereo_nodes(Registry& registry) {
  registry.add<stereo::CalibrateNode>();
  registry.add<stereo::RectifyNode>();
  registry.add<stereo::BlockMatchNode>();
  registry.add<stereo::SgmNode>();
  registry.add<stereo::OpenCvBmNode>();
  registry.add<stereo::OpenCvSgbmNode>();
  registry.add<stereo::DepthNode>();
  registry.add<stereo::ColorizeNode>();
  registry.add<stereo::PairNode>();
  registry.add<stereo::SplitNode>();
}

}  // namespace mxr
