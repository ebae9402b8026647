#include "nodes/stereo/rig_io.hpp"

#include <filesystem>
#include <opencv2/core/persistence.hpp>

#include "nodes/stereo/calibrate.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

namespace {

struct Key {
  const char* name;
  cv::Mat Rig::*mat;
  int rows, cols;  // 0, 0: distortion coefficients (a row or column of 4, 5, 8, 12, 14)
};

const Key kKeys[] = {{"K1", &Rig::K1, 3, 3}, {"D1", &Rig::D1, 0, 0}, {"K2", &Rig::K2, 3, 3},
                     {"D2", &Rig::D2, 0, 0}, {"R", &Rig::R, 3, 3},   {"T", &Rig::T, 3, 1},
                     {"E", &Rig::E, 3, 3},   {"F", &Rig::F, 3, 3},   {"R1", &Rig::R1, 3, 3},
                     {"R2", &Rig::R2, 3, 3}, {"P1", &Rig::P1, 3, 4}, {"P2", &Rig::P2, 3, 4},
                     {"Q", &Rig::Q, 4, 4}};

}  // namespace

void save_rig(const std::string& path, const Rig& rig) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw Error("cannot write rig file '" + path + "'");
    fs << "image_width" << rig.image_size.width << "image_height" << rig.image_size.height;
    for (const Key& k : kKeys) fs << k.name << rig.*k.mat;
    fs << "rms" << rig.rms;
  } catch (const cv::Exception& e) {
    throw Error("cannot write rig file '" + path + "': " + e.what());
  }
}

Rig load_rig(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw Error("rig file '" + path + "' does not exist");
  Rig rig;
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) throw Error("rig file '" + path + "' is not an OpenCV YAML/XML file");
    if (fs["image_width"].empty() || fs["image_height"].empty())
      throw Error("rig file '" + path + "' has no image_width / image_height");
    rig.image_size = {static_cast<int>(fs["image_width"]), static_cast<int>(fs["image_height"])};
    for (const Key& k : kKeys) {
      cv::Mat m;
      fs[k.name] >> m;
      if (m.empty()) throw Error("rig file '" + path + "' has no matrix " + k.name);
      const int n = m.rows * m.cols;
      const bool ok = k.cols ? m.rows == k.rows && m.cols == k.cols
                             : (m.rows == 1 || m.cols == 1) &&
                                   (n == 4 || n == 5 || n == 8 || n == 12 || n == 14);
      if (!ok)
        throw Error("rig file '" + path + "': " + k.name + " is " + std::to_string(m.rows) + "x" +
                    std::to_string(m.cols) + ", expected " +
                    (k.cols ? std::to_string(k.rows) + "x" + std::to_string(k.cols)
                            : std::string("4, 5, 8, 12 or 14 coefficients")));
      m.convertTo(rig.*k.mat, CV_64F);
    }
    if (!fs["rms"].empty()) rig.rms = static_cast<double>(fs["rms"]);
  } catch (const cv::Exception& e) {
    throw Error("rig file '" + path + "' cannot be read: " + e.what());
  }
  if (rig.image_size.width <= 0 || rig.image_size.height <= 0)
    throw Error("rig file '" + path + "' has image size " + std::to_string(rig.image_size.width) +
                "x" + std::to_string(rig.image_size.height));
  build_rectify_maps(rig);
  return rig;
}

}  // namespace mxr::stereo
