#include "nodes/marker/pose_params.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include "nodes/marker/pose.hpp"

namespace mxr::marker {

namespace {

bool parse_id(const std::string& key, int& id) {
  if (key.empty()) return false;
  char* end = nullptr;
  long v = std::strtol(key.c_str(), &end, 10);
  if (*end != '\0' || v < 0) return false;
  id = static_cast<int>(v);
  return true;
}

std::string check_tag_size(const json& v) {
  if (v.is_number()) return v.get<double>() >= 0 ? "" : "must be >= 0 metres (got " + v.dump() + ")";
  if (!v.is_object()) return "expected a size in metres or an object {\"<id>\": size, \"default\": size}, got " + v.dump();
  for (const auto& [key, size] : v.items()) {
    int id;
    if (key != "default" && !parse_id(key, id))
      return "key '" + key + "': expected a marker id (0, 1, ...) or \"default\"";
    if (!size.is_number() || size.get<double>() <= 0)
      return "key '" + key + "': expected a size > 0 metres, got " + size.dump();
  }
  return "";
}

}  // namespace

void add_intrinsics_params(NodeSpec& spec) {
  spec.param("camera", ParamKind::String, "",
             "intrinsics file (cv::FileStorage): K / D, camera_matrix / distortion_coefficients, a rig's K1 / D1, or M1 / D1")
      .param("fx", ParamKind::Float, 0.0, "focal length x, when no camera file (0 = not given)")
      .range(0, std::nullopt)
      .unit("px")
      .param("fy", ParamKind::Float, 0.0, "focal length y, when no camera file (0 = not given)")
      .range(0, std::nullopt)
      .unit("px")
      .param("cx", ParamKind::Float, 0.0, "principal point x (OpenCV pixel convention)")
      .unit("px")
      .param("cy", ParamKind::Float, 0.0, "principal point y (OpenCV pixel convention)")
      .unit("px")
      .param("dist", ParamKind::FloatArray, json::array(),
             "OpenCV distortion coefficients k1 k2 p1 p2 [k3 ...], with fx..cy")
      .check([](const json& v) {
        std::size_t n = v.size();
        return n == 0 || n == 4 || n == 5 || n == 8 || n == 12 || n == 14
                   ? std::string()
                   : "must hold 0, 4, 5, 8, 12 or 14 coefficients (got " + std::to_string(n) + ")";
      });
}

std::optional<CameraIntrinsics> read_intrinsics(const Params& params) {
  std::string file = params.str("camera");
  double fx = params.number("fx"), fy = params.number("fy");
  bool manual = fx > 0 || fy > 0;
  if (!file.empty() && manual)
    throw Error("give either 'camera' (" + file + ") or fx / fy / cx / cy, not both");
  if (!file.empty()) return read_camera_file(file);
  if (!manual) {
    if (!params.numbers("dist").empty()) throw Error("'dist' is given without fx / fy / cx / cy");
    return std::nullopt;
  }
  if (fx <= 0 || fy <= 0)
    throw Error("fx and fy must both be > 0 (got fx = " + std::to_string(fx) +
                ", fy = " + std::to_string(fy) + ")");
  return make_intrinsics(fx, fy, params.number("cx"), params.number("cy"), params.numbers("dist"));
}

void add_tag_size_param(NodeSpec& spec) {
  spec.param("tag_size", ParamKind::Json, 0.0,
             "black square edge for pose: one size, or {\"<id>\": size, \"default\": size}; 0 = no pose")
      .unit("m")
      .check(check_tag_size);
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

void read_pose_request(const Params& params, std::optional<TagSizes>& sizes, CameraIntrinsics& camera) {
  TagSizes asked(params.raw("tag_size"));
  std::optional<CameraIntrinsics> given = read_intrinsics(params);  // checked even without a size
  if (!asked.any()) return;
  if (!given) throw Error("tag_size asks for a pose but no intrinsics are given: set 'camera' or fx, fy, cx, cy");
  sizes = asked;
  camera = *given;
}

void add_refine_params(NodeSpec& spec) {
  spec.param("refine_pose", ParamKind::Enum, "photometric",
             "after the corner pose: none, or photometric (align the tag's own image over its area; "
             "near head-on tags 0.3 deg instead of 3.4 deg worst rotation error at 40 px)")
      .choices({"none", "photometric"})
      .param("refine_blur", ParamKind::Float, 0.8, "the camera's Gaussian blur, for refine_pose: photometric")
      .range(0.2, 5)
      .unit("px");
}

std::optional<PoseRefineConfig> read_refine_request(const Params& params) {
  if (params.str("refine_pose") == "none") return std::nullopt;
  PoseRefineConfig c;
  c.blur = params.number("refine_blur");
  return c;
}

void refine_marker_poses(Markers& markers, const cv::Mat& gray, const TagSizes& sizes,
                         const CameraIntrinsics& camera, const PoseRefineConfig& config,
                         const std::function<const MarkerTemplate&(int id)>& template_of,
                         BandPool& pool) {
  std::vector<std::size_t> posed;
  std::vector<const MarkerTemplate*> templates;
  for (std::size_t i = 0; i < markers.size(); ++i)
    if (markers[i].has_pose && sizes.of(markers[i].id) > 0) {
      posed.push_back(i);
      templates.push_back(&template_of(markers[i].id));
    }
  const auto refine = [&](std::size_t k) {
    Marker& m = markers[posed[k]];
    const double size = sizes.of(m.id);
    MarkerPose start{m.rotation, m.translation, m.reprojection_error};
    MarkerPose p = refine_marker_pose(gray, *templates[k], size, camera, start, config);
    m.rotation = p.rotation;
    m.translation = p.translation;
    m.reprojection_error = corner_reprojection_error(m.corners, size, p.rotation, p.translation, camera);
  };
  if (posed.empty()) return;
  // Every tag is refined on its own: band w takes tags w, w + n, ...
  const std::size_t n = static_cast<std::size_t>(pool.size());
  pool.run([&](int w) {
    for (std::size_t k = static_cast<std::size_t>(w); k < posed.size(); k += n) refine(k);
  });
}

void set_marker_poses(Markers& markers, const TagSizes& sizes, const CameraIntrinsics& camera) {
  for (Marker& m : markers)
    if (double size = sizes.of(m.id); size > 0) set_marker_pose(m, size, camera);
}

}  // namespace mxr::marker
