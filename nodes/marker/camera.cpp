#include "nodes/marker/camera.hpp"

#include <array>
#include <utility>

#include "nodes/storage.hpp"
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
      CameraIntrinsics cam;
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
      return cam;
    }
  } catch (const cv::Exception& e) {
    throw Error("camera file '" + path + "' cannot be read: " + e.err);
  }
  throw Error("camera file '" + path +
              "' holds none of K / D, camera_matrix / distortion_coefficients, K1 / D1, M1 / D1");
}

}  // namespace mxr::marker
