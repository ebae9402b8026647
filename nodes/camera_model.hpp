// One camera model for every node that needs intrinsics (body.bounding_sphere, marker.*,
// render.scene, stereo.depth), and one way to give it, the same on every node:
//
//   a `rig` input port   the preferred way: the node that knows the camera says so once.
//                        A rig gives its rectified left camera (P1, no distortion), since
//                        mxr's graphs rectify before they match, pick or track;
//   a `camera` param     a cv::FileStorage file (camera.hpp's keys below);
//   fx, fy, cx, cy       params in pixels (+ `dist` on nodes that undistort: marker.*).
//
// A node takes exactly one of them: a rig edge and intrinsics params together, or a
// camera file and fx..cy together, are errors that name both.
// Pixel convention: OpenCV's (the centre of the top-left pixel is (0, 0)).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

struct CameraModel {
  cv::Matx33d K = cv::Matx33d::zeros();
  cv::Mat D;        // 1xN CV_64F (N = 4, 5, 8, 12 or 14); empty = no distortion
  cv::Size size;    // the image size K holds for; 0x0 = not stated

  double fx() const { return K(0, 0); }
  double fy() const { return K(1, 1); }
  double cx() const { return K(0, 2); }
  double cy() const { return K(1, 2); }
  bool valid() const { return fx() > 0 && fy() > 0; }
};

CameraModel pinhole_camera(double fx, double fy, double cx, double cy, cv::Size size = {},
                           const std::vector<double>& dist = {});

// A cv::FileStorage file (YAML / XML) holding one of the key pairs K / D,
// camera_matrix / distortion_coefficients, K1 / D1 (a stereo rig file: its raw left
// camera) or M1 / D1 (OpenCV's stereo_calib sample), and the image size when it says
// (image_width / image_height). Throws mxr::Error naming the file and the keys it tried.
CameraModel read_camera_file(const std::string& path);

// The rectified left camera of a rig: K from P1, no distortion, the rig's image size.
// Throws mxr::Error when the rig has no 3x4 P1.
CameraModel rectified_left_camera(const Rig& rig);

// "fx 500, fy 500, cx 319.5, cy 239.5, 640x480" for messages.
std::string describe(const CameraModel& camera);

// What a node's camera params say (the `camera` file already resolved against the graph
// file's folder); dist only on nodes that undistort.
struct CameraParamValues {
  std::string file;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<double> dist;
};

// The spec rules: "" when the values make sense together, else what is wrong.
std::string camera_params_rule(const CameraParamValues& v);
std::string check_dist(const json& dist);

// camera, fx, fy, cx, cy for node class N; DistortedCameraParams adds dist.
template <class N>
struct CameraParams {
  static inline const ParamHandle<N, InputPath> kCamera{"camera"};
  static inline const ParamHandle<N, double> kFx{"fx"}, kFy{"fy"}, kCx{"cx"}, kCy{"cy"};

  static NodeSpec& declare(NodeSpec& spec) {
    return declare_handles(spec).rule(kFx, "a camera file or fx..cy, not both",
                                      [](const Params& p) { return camera_params_rule(read(p)); });
  }
  static CameraParamValues read(const Params& p) {
    return {p.get(kCamera), p.get(kFx), p.get(kFy), p.get(kCx), p.get(kCy), {}};
  }

 protected:
  static NodeSpec& declare_handles(NodeSpec& spec) {
    return spec
        .param(kCamera, "",
               "intrinsics file (cv::FileStorage): K / D, camera_matrix / distortion_coefficients, "
               "a rig's K1 / D1, or M1 / D1; instead of a rig edge or fx..cy")
        .param(kFx, 0.0, "focal length x, instead of a rig edge or camera file (0 = not given)")
        .range(0, std::nullopt)
        .unit("px")
        .param(kFy, 0.0, "focal length y, with fx (0 = fx)")
        .range(0, std::nullopt)
        .unit("px")
        .param(kCx, 0.0, "principal point x, with fx (OpenCV pixel centres)")
        .unit("px")
        .param(kCy, 0.0, "principal point y, with fx (OpenCV pixel centres)")
        .unit("px");
  }
};

template <class N>
struct DistortedCameraParams : CameraParams<N> {
  using Base = CameraParams<N>;
  static inline const ParamHandle<N, std::vector<double>> kDist{"dist"};

  static NodeSpec& declare(NodeSpec& spec) {
    Base::declare_handles(spec)
        .param(kDist, {}, "OpenCV distortion coefficients k1 k2 p1 p2 [k3 ...], with fx..cy")
        .check(check_dist);
    return spec.rule(Base::kFx, "a camera file or fx..cy (and dist), not both",
                     [](const Params& p) { return camera_params_rule(read(p)); });
  }
  static CameraParamValues read(const Params& p) {
    CameraParamValues v = Base::read(p);
    v.dist = p.get(kDist);
    return v;
  }
};

// The intrinsics of a node with a `rig` input and the camera params, decided in open()
// and read per firing.
class CameraInput {
 public:
  // Throws mxr::Error when a rig edge and params both give the camera, when (with
  // `required`) neither does, or when the camera file cannot be read.
  void open(const CameraParamValues& params, const OpenContext& ctx, int rig_port, bool required);
  // The camera of this firing: the rig's when one is connected (throws mxr::Error when
  // none has arrived yet), else the params'; nullptr when neither was given.
  const CameraModel* get(const Rig* rig);
  bool from_rig() const { return from_rig_; }
  // The params' camera, or nullptr (always with a rig).
  const CameraModel* fixed() const { return fixed_ ? &*fixed_ : nullptr; }

 private:
  std::optional<CameraModel> fixed_;
  bool from_rig_ = false;
  CameraModel rig_camera_;
};

}  // namespace mxr
