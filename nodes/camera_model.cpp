#include "nodes/camera_model.hpp"

#include <array>
#include <sstream>
#include <utility>

#include "nodes/storage.hpp"

namespace mxr {

CameraModel pinhole_camera(double fx, double fy, double cx, double cy, cv::Size size,
                           const std::vector<double>& dist) {
  CameraModel cam;
  cam.K = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  if (!dist.empty()) cam.D = cv::Mat(dist, true).reshape(1, 1);
  cam.size = size;
  return cam;
}

CameraModel read_camera_file(const std::string& path) {
  cv::FileStorage fs = open_storage(path, "camera file");
  // M1 / D1: what OpenCV's stereo_calib sample writes (intrinsics.yml).
  static const std::array<std::pair<const char*, const char*>, 4> keys{
      {{"K", "D"}, {"camera_matrix", "distortion_coefficients"}, {"K1", "D1"}, {"M1", "D1"}}};
  try {
    for (const auto& [k_key, d_key] : keys) {
      if (fs[k_key].empty()) continue;
      cv::Mat K, D;
      std::string problem;
      if (!read_matrix(fs[k_key], K, problem)) throw Error("camera file '" + path + "': " + k_key + " " + problem);
      if (K.rows != 3 || K.cols != 3)
        throw Error("camera file '" + path + "': " + k_key + " must be 3x3 (got " +
                    std::to_string(K.rows) + "x" + std::to_string(K.cols) + ")");
      if (!fs[d_key].empty() && !read_matrix(fs[d_key], D, problem))
        throw Error("camera file '" + path + "': " + d_key + " " + problem);
      CameraModel cam;
      cam.K = cv::Matx33d(K.ptr<double>());
      if (!D.empty()) {
        cam.D = D.reshape(1, 1).clone();
        const int n = cam.D.cols;
        if ((D.rows != 1 && D.cols != 1) || (n != 4 && n != 5 && n != 8 && n != 12 && n != 14))
          throw Error("camera file '" + path + "': " + d_key + " must be a row or column of 4, 5, 8, 12 or 14 coefficients (got " +
                      std::to_string(D.rows) + "x" + std::to_string(D.cols) + ")");
      }
      if (!cam.valid())
        throw Error("camera file '" + path + "': " + k_key + " has no positive focal length");
      double width = 0, height = 0;
      if (read_number(fs["image_width"], width) && read_number(fs["image_height"], height) && width >= 1 &&
          height >= 1 && width <= 1 << 16 && height <= 1 << 16)
        cam.size = {static_cast<int>(width), static_cast<int>(height)};
      return cam;
    }
  } catch (const cv::Exception& e) {
    throw Error("camera file '" + path + "' cannot be read: " + e.err);
  }
  throw Error("camera file '" + path +
              "' holds none of K / D, camera_matrix / distortion_coefficients, K1 / D1, M1 / D1");
}

CameraModel rectified_left_camera(const Rig& rig) {
  if (rig.P1.rows != 3 || rig.P1.cols != 4 || rig.P1.type() != CV_64F)
    throw Error("rig has no 3x4 CV_64F P1 (rectified left projection)");
  CameraModel cam;
  cam.K = cv::Matx33d(rig.P1.at<double>(0, 0), rig.P1.at<double>(0, 1), rig.P1.at<double>(0, 2),
                      rig.P1.at<double>(1, 0), rig.P1.at<double>(1, 1), rig.P1.at<double>(1, 2),
                      0, 0, 1);
  cam.size = rig.image_size;
  return cam;
}

std::string describe(const CameraModel& camera) {
  std::ostringstream s;
  s << "fx " << camera.fx() << ", fy " << camera.fy() << ", cx " << camera.cx() << ", cy "
    << camera.cy();
  if (camera.size.area() > 0) s << ", " << camera.size.width << "x" << camera.size.height;
  return s.str();
}

std::string check_dist(const json& v) {
  const std::size_t n = v.size();
  return n == 0 || n == 4 || n == 5 || n == 8 || n == 12 || n == 14
             ? std::string()
             : "must hold 0, 4, 5, 8, 12 or 14 coefficients (got " + std::to_string(n) + ")";
}

namespace {
bool manual(const CameraParamValues& v) { return v.fx > 0 || v.fy > 0 || v.cx != 0 || v.cy != 0; }
}  // namespace

std::string camera_params_rule(const CameraParamValues& v) {
  if (!v.file.empty() && (manual(v) || !v.dist.empty()))
    return "give the camera once: 'camera' (" + v.file + ") or fx, fy, cx, cy, not both";
  if (manual(v) && v.fx <= 0)
    return "fx must be > 0 when fy, cx or cy are given (got fx = " + json(v.fx).dump() + ")";
  if (!manual(v) && v.file.empty() && !v.dist.empty()) return "'dist' is given without fx, fy, cx, cy";
  return "";
}

void CameraInput::open(const CameraParamValues& v, const OpenContext& ctx, int rig_port, bool required) {
  from_rig_ = !ctx.input_type(rig_port).empty();
  if (std::string err = camera_params_rule(v); !err.empty()) throw Error(err);
  if (from_rig_ && (!v.file.empty() || manual(v)))
    throw Error("give the camera once: the 'rig' input is connected, so drop the " +
                std::string(v.file.empty() ? "fx, fy, cx, cy" : "'camera'") + " params");
  fixed_.reset();
  if (!v.file.empty())
    fixed_ = read_camera_file(v.file);
  else if (manual(v))
    fixed_ = pinhole_camera(v.fx, v.fy > 0 ? v.fy : v.fx, v.cx, v.cy, {}, v.dist);
  if (required && !from_rig_ && !fixed_)
    throw Error("no intrinsics: connect a rig to the 'rig' input, or set 'camera' (a file) or fx, fy, cx, cy");
}

const CameraModel* CameraInput::get(const Rig* rig) {
  // A rig on an input that open() saw unconnected: only a test harness can do that.
  if (!from_rig_ && rig != nullptr) throw Error("a rig arrived on the 'rig' input, which was not connected at open");
  if (!from_rig_) return fixed();
  if (rig == nullptr) throw Error("no rig has arrived on the 'rig' input yet");
  rig_camera_ = rectified_left_camera(*rig);
  return &rig_camera_;
}

}  // namespace mxr
