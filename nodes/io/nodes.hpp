// The io area: sources (counter, test_pattern, images, video, stereo_images, push) and
// sinks (null, image, video, jsonl).
#pragma once

#include <string>

#include "nodes/io/synthetic_ar.hpp"
#include "runtime/registry.hpp"

namespace mxr {

// What a source.synthetic_ar node's validated params ask for.
SyntheticArOptions synthetic_ar_options(const Params& params);

// What a sink.video node's validated params ask for (the fourcc resolved from the path).
struct VideoFileOptions {
  std::string path, fourcc;
  double fps = 30;
};
VideoFileOptions video_file_options(const Params& params);

void register_io_sources(Registry& registry);
void register_io_sinks(Registry& registry);
void register_io_push(Registry& registry);

}  // namespace mxr
