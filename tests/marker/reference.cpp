#include "tests/marker/reference.hpp"

#include <cstdio>
#include <fstream>

namespace mxr::marker::reference {

std::vector<Detection> read(const std::string& path) {
  std::vector<Detection> out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    Detection d;
    double v[8];
    if (std::sscanf(line.c_str(), "%d, (%lf %lf), (%lf %lf), (%lf %lf), (%lf %lf)", &d.id, &v[0], &v[1],
                    &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]) != 9)
      continue;
    for (int c = 0; c < 4; ++c) d.corners[c] = cv::Point2d(v[2 * c], v[2 * c + 1]);
    out.push_back(d);
  }
  return out;
}

Match match(const std::vector<Detection>& ref, const Markers& found, double max_corner_px,
            Metric metric) {
  Match m;
  std::vector<bool> used(found.size(), false);
  for (const Detection& r : ref) {
    cv::Point2d rc = (r.corners[0] + r.corners[1] + r.corners[2] + r.corners[3]) * 0.25;
    int best = -1;
    double best_dist = 1e9;
    for (std::size_t i = 0; i < found.size(); ++i) {
      if (used[i] || found[i].id != r.id) continue;
      cv::Point2d fc(found[i].centre);
      double d = cv::norm(fc - rc);
      if (d < best_dist) best_dist = d, best = static_cast<int>(i);
    }
    if (best < 0) continue;
    double worst = 0;
    for (int c = 0; c < 4; ++c) {
      cv::Point2d d = cv::Point2d(found[best].corners[c]) - r.corners[c];
      worst = std::max(worst, metric == Metric::Euclidean ? cv::norm(d) : std::max(std::abs(d.x), std::abs(d.y)));
    }
    if (worst > max_corner_px) continue;
    used[best] = true;
    ++m.matched;
    m.max_corner = std::max(m.max_corner, worst);
  }
  for (bool u : used) m.unmatched_found += u ? 0 : 1;
  return m;
}

}  // namespace mxr::marker::reference
