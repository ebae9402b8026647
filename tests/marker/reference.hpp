// Reference detection lists of ../shared/data/markers (MANIFEST.md): one line per marker,
// `id, (x0 y0), (x1 y1), (x2 y2), (x3 y3)`, in the order and pixel convention the file's
// source uses.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/types.hpp"

namespace mxr::marker::reference {

struct Detection {
  int id = -1;
  std::array<cv::Point2d, 4> corners;
};

// Empty when the file is absent.
std::vector<Detection> read(const std::string& path);

struct Match {
  int matched = 0;          // reference detections found with the same id
  double max_corner = 0;    // px, worst corner distance among the matched ones
  int unmatched_found = 0;  // detections no reference detection claims
};

enum class Metric { Euclidean, PerAxis };  // PerAxis: max(|dx|, |dy|), OpenCV's test's rule

// Pairs each reference detection (already in marker order and OpenCV pixels) with the
// detection of the same id whose centre is nearest, within `max_corner_px` for all four corners.
Match match(const std::vector<Detection>& ref, const Markers& found, double max_corner_px,
            Metric metric = Metric::Euclidean);

}  // namespace mxr::marker::reference
