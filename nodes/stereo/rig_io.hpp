// A rig on disk: OpenCV FileStorage, YAML or XML by the file's extension (as the thesis
// kept its mappings in XML). Keys: image_width, image_height, K1 D1 K2 D2 R T E F R1 R2 P1
// P2 Q, rms. Maps are not stored; load_rig rebuilds them.
#pragma once

#include <string>

#include "nodes/types.hpp"

namespace mxr::stereo {

// Throws mxr::Error when the file cannot be written.
void save_rig(const std::string& path, const Rig& rig);

// The largest image side a rig file may give (its maps take 12 bytes a pixel).
inline constexpr int kMaxRigSide = 16384;

// The rig in `path` without its rectification maps. Throws mxr::Error naming the file and
// what is wrong when it is missing, not a FileStorage file, lacks a key, or holds a
// matrix of the wrong shape or a value that is not a finite number.
Rig read_rig(const std::string& path);

// read_rig, then the rectification maps.
Rig load_rig(const std::string& path);

}  // namespace mxr::stereo
