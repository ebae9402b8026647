#include "nodes/types.hpp"

#include <cmath>

#include "nodes/scene.hpp"

namespace mxr {

double Rig::baseline() const {
  if (P2.empty() || focal() == 0) return 0;
  return std::abs(P2.at<double>(0, 3)) / focal();
}

namespace {

json mat_values(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  json rows = json::array();
  for (int r = 0; r < d.rows; ++r) {
    json row = json::array();
    for (int c = 0; c < d.cols * d.channels(); ++c) row.push_back(d.at<double>(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

json point(cv::Point2f p) { return json::array({p.x, p.y}); }

}  // namespace

namespace {

std::string type_name(const cv::Mat& m) {
  static const char* depths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  return std::string(depths[m.depth()]) + "C" + std::to_string(m.channels());
}

}  // namespace

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string describe(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows) + " CV_" + type_name(m);
}

json to_json(const cv::Mat& m) {
  json j = {{"rows", m.rows}, {"cols", m.cols}, {"type", type_name(m)}};
  if (!m.empty()) {
    cv::Scalar mean = cv::mean(m);
    j["mean"] = json::array();
    for (int c = 0; c < m.channels() && c < 4; ++c) j["mean"].push_back(mean[c]);
  }
  return j;
}

json to_json(const Rig& rig) {
  return {{"image_size", {rig.image_size.width, rig.image_size.height}},
          {"K1", mat_values(rig.K1)},
          {"K2", mat_values(rig.K2)},
          {"T", mat_values(rig.T)},
          {"focal", rig.focal()},
          {"baseline", rig.baseline()},
          {"rms", rig.rms}};
}

json to_json(const Blobs2d& blobs) {
  json out = json::array();
  for (const Blob2d& b : blobs)
    out.push_back({{"bbox", {b.bbox.x, b.bbox.y, b.bbox.width, b.bbox.height}},
                   {"ellipse",
                    {{"centre", point(b.ellipse.center)},
                     {"size", {b.ellipse.size.width, b.ellipse.size.height}},
                     {"angle", b.ellipse.angle}}},
                   {"centre", point(b.centre)},
                   {"area", b.area}});
  return out;
}

json to_json(const Spheres3d& spheres) {
  json out = json::array();
  for (const Sphere3d& s : spheres)
    out.push_back({{"centre", {s.centre.x, s.centre.y, s.centre.z}},
                   {"radius", s.radius},
                   {"blob", s.blob}});
  return out;
}

json to_json(const Markers& markers) {
  json out = json::array();
  for (const Marker& m : markers) {
    json corners = json::array();
    for (const auto& c : m.corners) corners.push_back(point(c));
    json j = {{"id", m.id},
              {"family", m.family},
              {"corners", corners},
              {"centre", point(m.centre)},
              {"hamming", m.hamming},
              {"decision_margin", m.decision_margin}};
    if (m.has_pose) {
      json r = json::array();
      for (int i = 0; i < 3; ++i)
        r.push_back({m.rotation(i, 0), m.rotation(i, 1), m.rotation(i, 2)});
      j["rotation"] = r;
      j["translation"] = {m.translation[0], m.translation[1], m.translation[2]};
      j["reprojection_error"] = m.reprojection_error;
    }
    out.push_back(std::move(j));
  }
  return out;
}

json to_json(const Events& events) {
  json out = json::array();
  for (const Event& e : events)
    out.push_back({{"kind", e.kind},
                   {"object", e.object},
                   {"sphere", e.sphere},
                   {"distance", e.distance}});
  return out;
}

void register_vision_types(PortTypeRegistry& types) {
  auto mat = [](const cv::Mat& m) { return to_json(m); };
  types.add<cv::Mat>("image", "an 8-bit image, grey or BGR: for nodes that take either", mat);
  types.add<cv::Mat>("image.gray8", "8-bit single-channel image (CV_8UC1)", mat, "image");
  types.add<cv::Mat>("image.bgr8", "8-bit BGR image (CV_8UC3)", mat, "image");
  types.add<cv::Mat>("mask", "8-bit mask, 0 or 255 (CV_8UC1)", mat, "image.gray8");
  types.add<cv::Mat>("disparity", "disparity in float pixels, invalid = NaN (CV_32FC1)", mat);
  types.add<cv::Mat>("depth", "depth along z in metres, invalid = NaN (CV_32FC1)", mat);
  types.add<cv::Mat>("points3d", "3D points in metres, camera frame (CV_32FC3)", mat);
  types.add<Rig>("rig", "stereo calibration: K, D, R, T, rectification, Q, maps",
                 [](const Rig& r) { return to_json(r); });
  types.add<Blobs2d>("blobs2d", "2D bodies: bbox, ellipse, centre, area",
                     [](const Blobs2d& b) { return to_json(b); });
  types.add<Spheres3d>("spheres3d", "3D bounding spheres, metres, camera frame",
                       [](const Spheres3d& s) { return to_json(s); });
  types.add<Markers>("markers", "fiducial markers: id, family, corners, pose",
                     [](const Markers& m) { return to_json(m); });
  types.add<Events>("events", "collisions between spheres and virtual objects",
                    [](const Events& e) { return to_json(e); });
  types.add<SceneState>("scene_state", "the scene's objects this frame: pose, shown, touched, colour",
                        [](const SceneState& s) { return to_json(s); });
}

}  // namespace mxr
