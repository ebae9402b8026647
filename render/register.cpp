#include "nodes/register_all.hpp"
#include "render/render_node.hpp"

namespace mxr {

void register_render_nodes(Registry& registry) { registry.add<render::RenderScene>(); }

}  // namespace mxr
