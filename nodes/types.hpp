// The value types that flow between mxr's vision nodes, and their port type names.
// Conventions (DESIGN.md): OpenCV camera frame (x right, y down, z forward, metres);
// pixel (0, 0) is the centre of the top-left pixel.
//
//   image        cv::Mat CV_8UC1 or CV_8UC3 (what image.bgr8 and image.gray8 stand in for)
//   image.bgr8   cv::Mat CV_8UC3        image.gray8  cv::Mat CV_8UC1
//   mask         cv::Mat CV_8UC1, 0/255 (stands in for image.gray8)
//   disparity    cv::Mat CV_32FC1, pixels, invalid = NaN
//   depth        cv::Mat CV_32FC1, metres along z, invalid = NaN
//   points3d     cv::Mat CV_32FC3, metres, invalid = NaN
//   rig          mxr::Rig            blobs2d   mxr::Blobs2d
//   spheres3d    mxr::Spheres3d      markers   mxr::Markers
//   events       mxr::Events         scene_state  mxr::SceneState (nodes/scene.hpp)
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runtime/registry.hpp"

namespace mxr {

// A calibrated stereo rig: OpenCV stereoCalibrate + stereoRectify (Bouguet) results, and
// the rectification maps built from them. Camera 1 is the left camera.
struct Rig {
  cv::Size image_size;
  cv::Mat K1, D1, K2, D2;  // intrinsics, distortion
  cv::Mat R, T, E, F;      // camera 2 relative to camera 1
  cv::Mat R1, R2, P1, P2, Q;
  double rms = 0;  // stereo calibration RMS reprojection error, px
  // Rectification maps (CV_16SC2 + CV_16UC1, cv::remap's fast form); empty until built.
  cv::Mat map1x, map1y, map2x, map2y;

  double focal() const { return P1.empty() ? 0 : P1.at<double>(0, 0); }
  double baseline() const;  // metres, from P2 (|Tx| / f)
};

struct Blob2d {
  cv::Rect bbox;
  cv::RotatedRect ellipse;
  cv::Point2f centre;
  double area = 0;  // contour area, px^2
};
using Blobs2d = std::vector<Blob2d>;

struct Sphere3d {
  cv::Point3d centre;  // metres, camera frame
  double radius = 0;   // metres
  int blob = -1;       // index of the blob it came from
};
using Spheres3d = std::vector<Sphere3d>;

struct Marker {
  int id = -1;
  std::string family;
  std::array<cv::Point2f, 4> corners;  // OpenCV pixel convention; order documented by the detector
  cv::Point2f centre;
  int hamming = 0;  // -1: the detector does not report it (ArUco)
  float decision_margin = 0;
  bool has_pose = false;
  cv::Matx33d rotation = cv::Matx33d::eye();  // marker frame -> camera frame
  cv::Vec3d translation{0, 0, 0};              // metres, camera frame
  double reprojection_error = 0;               // px, RMS over the corners
};
using Markers = std::vector<Marker>;

// A collision between a hand sphere and a virtual object.
struct Event {
  std::string kind;    // "enter", "stay", "exit"
  std::string object;  // the virtual object's name
  int sphere = -1;     // index into the spheres3d packet
  double distance = 0; // centre distance minus radii, metres (negative = overlapping)
};
using Events = std::vector<Event>;

// Registers the port types above.
void register_vision_types(PortTypeRegistry& types);

// JSON views used by sink.jsonl and eval nodes.
json to_json(const cv::Mat& m);
json to_json(const Rig& rig);
json to_json(const Blobs2d& blobs);
json to_json(const Spheres3d& spheres);
json to_json(const Markers& markers);
json to_json(const Events& events);

// The inverse of to_json for the struct types, for values made outside C++ (Python's push
// and a Python node's emit): the same fields, those with a default (a sphere's blob, a
// marker's hamming, margin and pose) optional, any other field refused. A wrong value
// throws mxr::Error naming its JSON pointer and what was expected:
// "/0/centre: expected an array of 3 numbers, got [1,2]".
Blobs2d blobs2d_from_json(const json& j);
Spheres3d spheres3d_from_json(const json& j);
Markers markers_from_json(const json& j);
Events events_from_json(const json& j);
// A packet of port type `type` from its JSON view (errors prefixed with the type's name);
// nullopt for a type with no inverse (images, rig, scene_state, int, scalar).
std::optional<Packet> packet_from_json(const PortType& type, const json& j, std::int64_t seq, Nanos capture);

// JSON has no NaN: a score that is undefined (NaN) or infinite is written as null.
json finite_or_null(double v);

// "640x480 CV_8UC3": a matrix as error messages name it (what was got, beside what was wanted).
std::string describe(const cv::Mat& m);

}  // namespace mxr
