// Every node type mxr ships, registered explicitly: one function per area.
#pragma once

#include "runtime/registry.hpp"

namespace mxr {

// register_<area>_nodes for each area of CMakeLists.txt's MXR_AREAS (nodes/<area>/register.cpp).
void register_io_nodes(Registry& registry);
void register_util_nodes(Registry& registry);
void register_extract_nodes(Registry& registry);
void register_mask_nodes(Registry& registry);
void register_morph_nodes(Registry& registry);
void register_body_nodes(Registry& registry);
void register_stereo_nodes(Registry& registry);
void register_marker_nodes(Registry& registry);
void register_calib_nodes(Registry& registry);
void register_interact_nodes(Registry& registry);
void register_eval_nodes(Registry& registry);
void register_render_nodes(Registry& registry);

// Port types and every area above; the registry graphrun and the tests use.
void register_all(Registry& registry);
const Registry& builtin_registry();

}  // namespace mxr
