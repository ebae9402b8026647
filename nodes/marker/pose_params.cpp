#include "nodes/marker/pose_params.hpp"

#include <algorithm>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "nodes/marker/pose.hpp"
#include "runtime/json_pos.hpp"

namespace mxr::marker {

namespace {

// A marker id as a key: decimal digits, no sign, space or leading zero, so that no two keys
// name one id.
bool parse_id(const std::string& key, int& id) {
  if (key.empty() || key.size() > 9 || (key.size() > 1 && key[0] == '0')) return false;
  if (!std::all_of(key.begin(), key.end(), [](char c) { return c >= '0' && c <= '9'; })) return false;
  id = std::stoi(key);
  return true;
}

}  // namespace

std::string check_tag_size(const json& v) {
  if (v.is_number()) return v.get<double>() >= 0 ? "" : "must be >= 0 metres (got " + show_json(v) + ")";
  if (!v.is_object()) return "expected a size in metres or an object {\"<id>\": size, \"default\": size}, got " + show_json(v);
  for (const auto& [key, size] : v.items()) {
    int id;
    if (key != "default" && !parse_id(key, id))
      return "key '" + key + "': expected a marker id (0, 1, ...) or \"default\"";
    if (!size.is_number() || size.get<double>() <= 0)
      return "key '" + key + "': expected a size > 0 metres, got " + show_json(size);
  }
  return "";
}


void open_pose_camera(const PoseRequest& request, const OpenContext& ctx, int rig_port, CameraInput& camera) {
  camera.open(request.camera, ctx, rig_port, false);  // a bad file fails even without a size
  if (request.sizes && !camera.from_rig() && camera.fixed() == nullptr)
    throw Error("tag_size asks for a pose but no intrinsics are given: connect a rig, or set 'camera' or fx, fy, cx, cy");
}

TagSizes::TagSizes(const json& tag_size) {
  if (tag_size.is_number()) {
    default_ = tag_size.get<double>();
    return;
  }
  for (const auto& [key, size] : tag_size.items()) {
    int id;
    if (key == "default")
      default_ = size.get<double>();
    else if (parse_id(key, id))
      by_id_[id] = size.get<double>();
  }
}

double TagSizes::of(int id) const {
  auto it = by_id_.find(id);
  return it != by_id_.end() ? it->second : default_;
}

std::vector<std::pair<int, RefineFallback>> refine_marker_poses(
    Markers& markers, const cv::Mat& gray, const TagSizes& sizes, const CameraModel& camera,
    const PoseRefineConfig& config, const std::function<const MarkerTemplate&(int id)>& template_of,
    BandPool& pool, RefineTracks* tracks) {
  std::vector<std::size_t> posed;
  std::vector<const MarkerTemplate*> templates;
  for (std::size_t i = 0; i < markers.size(); ++i)
    if (markers[i].has_pose && sizes.of(markers[i].id) > 0) {
      posed.push_back(i);
      templates.push_back(&template_of(markers[i].id));
    }
  // Each tag's track, looked up here: the pool's threads only use them.
  std::vector<RefineTrack*> track(posed.size(), nullptr);
  if (tracks != nullptr) {
    std::map<int, int> seen;
    for (const Marker& m : markers) ++seen[m.id];
    const auto once = [&](int id) {
      const auto it = seen.find(id);
      return it != seen.end() && it->second == 1;
    };
    for (auto it = tracks->begin(); it != tracks->end();) it = once(it->first) ? std::next(it) : tracks->erase(it);
    for (std::size_t k = 0; k < posed.size(); ++k)
      if (const int id = markers[posed[k]].id; once(id)) track[k] = &(*tracks)[id];
  }
  std::vector<RefineFallback> why(posed.size(), RefineFallback::None);
  const auto refine = [&](std::size_t k) {
    Marker& m = markers[posed[k]];
    const double size = sizes.of(m.id);
    MarkerPose start{m.rotation, m.translation, m.reprojection_error};
    MarkerPose p = refine_marker_pose(gray, *templates[k], size, camera, start, config, &why[k], track[k]);
    m.rotation = p.rotation;
    m.translation = p.translation;
    m.reprojection_error = corner_reprojection_error(m.corners, size, p.rotation, p.translation, camera);
  };
  std::vector<std::pair<int, RefineFallback>> kept;
  if (posed.empty()) return kept;
  // Every tag is refined on its own: band w takes tags w, w + n, ...
  const std::size_t n = static_cast<std::size_t>(pool.size());
  pool.run([&](int w) {
    for (std::size_t k = static_cast<std::size_t>(w); k < posed.size(); k += n) refine(k);
  });
  for (std::size_t k = 0; k < posed.size(); ++k)
    if (why[k] != RefineFallback::None) kept.emplace_back(markers[posed[k]].id, why[k]);
  return kept;
}

void set_marker_poses(Markers& markers, const TagSizes& sizes, const CameraModel& camera) {
  for (Marker& m : markers)
    if (double size = sizes.of(m.id); size > 0) set_marker_pose(m, size, camera);
}

void smooth_marker_poses(Markers& markers, const TagSizes& sizes, const CameraModel& camera, PoseSmoother& smoother,
                         Nanos time) {
  for (Marker& m : markers) {
    const double size = sizes.of(m.id);
    if (!m.has_pose || size <= 0) continue;
    smoother.apply(m, size, time);
    m.reprojection_error = corner_reprojection_error(m.corners, size, m.rotation, m.translation, camera);
  }
}

}  // namespace mxr::marker
