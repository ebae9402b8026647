// Calibration files (cv::FileStorage: YAML, XML or JSON) read with checks: a file is
// opened with its own errors, and a small matrix (K, D, R, T, ...) is checked before
// OpenCV reads it, because `node >> mat` allocates the rows x cols a file claims before it
// counts the values there (a hostile file may claim gigabytes) and asserts on the rest.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace mxr {

// The largest side of a stored matrix mxr reads (a rig's P is 3x4, distortion 1x14).
inline constexpr int kMaxStoredMatrixSide = 16;

// Opens `path` for reading; throws mxr::Error "<what> '<path>' ..." when it is missing
// or OpenCV cannot parse it.
cv::FileStorage open_storage(const std::string& path, const std::string& what);

// The opencv-matrix at `node` as CV_64F. False, with `problem` set ("is not a matrix",
// "holds 8 values for 3x3", ...), when it is not one of at most kMaxStoredMatrixSide a side.
bool read_matrix(const cv::FileNode& node, cv::Mat& out, std::string& problem);

// An integer or real scalar at `node`; false when it is something else.
bool read_number(const cv::FileNode& node, double& out);

}  // namespace mxr
