// A rig on disk: OpenCV FileStorage, YAML or XML by the file's extension (as the thesis
// kept its mappings in XML). Keys: image_width, image_height, K1 D1 K2 D2 R T E F R1 R2 P1
// P2 Q, rms. Maps are not stored; load_rig rebuilds them.
#pragma once

#include <string>

#include "nodes/types.hpp"

namespace mxr::stereo {

// Throws mxr::Error when the file cannot be written.
void save_rig(const std::string& path, const Rig& rig);

// Throws mxr::Error naming the file and what is wrong when it is missing, not a
// FileStorage file, lacks a key, or holds a matrix of the wrong shape.
Rig load_rig(const std::string& path);

}  // namespace mxr::stereo
