// The io area: sources (counter, test_pattern, images, video, stereo_images, push) and
// sinks (null, image, video, jsonl).
#pragma once

#include "runtime/registry.hpp"

namespace mxr {

void register_io_sources(Registry& registry);
void register_io_sinks(Registry& registry);
void register_io_push(Registry& registry);

}  // namespace mxr
