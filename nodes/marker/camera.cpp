#include "nodes/marker/camera.hpp"

#include <array>
#include <filesystem>
#include <utility>

#include "runtime/error.hpp"

namespace mxr::marker {

CameraIntrinsics make_intrinsics(double fx, double fy, double cx, double cy,
                                 const std::vector<double>& dist) {
  CameraIntrinsics cam;
  cam.K = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  if (!dist.empty()) cam.D = cv::Mat(dist, true).reshape(1, 1);
  return cam;
}

CameraIntrinsics read_camera_file(const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    throw Error("camera file '" + path + "' cannot be opened: no such file");
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error("camera file '" + path + "' cannot be parsed: " + e.what());
  }
  if (!fs.isOpened()) throw Error("camera file '" + path + "' cannot be opened");

  // M1 / D1: what OpenCV's stereo_calib sample writes (intrinsics.yml).
  static const std::array<std::pair<const char*, const char*>, 4> keys{
      {{"K", "D"}, {"camera_matrix", "distortion_coefficients"}, {"K1", "D1"}, {"M1", "D1"}}};
  for (const auto& [k_key, d_key] : keys) {
    cv::FileNode k_node = fs[k_key];
    if (k_node.empty()) continue;
    cv::Mat K, D;
    k_node >> K;
    fs[d_key] >> D;
    if (K.rows != 3 || K.cols != 3)
      throw Error("camera file '" + path + "': " + k_key + " must be 3x3 (got " +
                  std::to_string(K.rows) + "x" + std::to_string(K.cols) + ")");
    CameraIntrinsics cam;
    K.convertTo(K, CV_64F);
    cam.K = cv::Matx33d(K.ptr<double>());
    if (!D.empty()) {
      D.convertTo(D, CV_64F);
      cam.D = D.reshape(1, 1).clone();
      int n = cam.D.cols;
      if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
        throw Error("camera file '" + path + "': " + d_key +
                    " must hold 4, 5, 8, 12 or 14 coefficients (got " + std::to_string(n) + ")");
    }
    if (!cam.valid())
      throw Error("camera file '" + path + "': " + k_key + " has no positive focal length");
    return cam;
  }
  throw Error("camera file '" + path +
              "' holds none of K / D, camera_matrix / distortion_coefficients, K1 / D1, M1 / D1");
}

}  // namespace mxr::marker
