#include "nodes/stereo/rig_io.hpp"

#include <cmath>
#include <filesystem>
#include <opencv2/core/persistence.hpp>

#include "nodes/stereo/calibrate.hpp"
#include "nodes/storage.hpp"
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

Rig read_rig(const std::string& path) {
  cv::FileStorage fs = open_storage(path, "rig file");
  Rig rig;
  try {
    double w = 0, h = 0;
    if (!read_number(fs["image_width"], w) || !read_number(fs["image_height"], h))
      throw Error("rig file '" + path + "' has no image_width / image_height numbers");
    if (w < 1 || h < 1 || w > kMaxRigSide || h > kMaxRigSide || w != std::floor(w) || h != std::floor(h))
      throw Error("rig file '" + path + "' has image size " + cv::format("%.10gx%.10g", w, h) +
                  ", expected whole pixels in [1, " + std::to_string(kMaxRigSide) + "]");
    rig.image_size = {static_cast<int>(w), static_cast<int>(h)};
    for (const Key& k : kKeys) {
      cv::Mat m;
      std::string problem;
      if (fs[k.name].empty()) throw Error("rig file '" + path + "' has no matrix " + k.name);
      if (!read_matrix(fs[k.name], m, problem)) throw Error("rig file '" + path + "': " + k.name + " " + problem);
      const int n = m.rows * m.cols;
      const bool ok = k.cols ? m.rows == k.rows && m.cols == k.cols
                             : (m.rows == 1 || m.cols == 1) &&
                                   (n == 4 || n == 5 || n == 8 || n == 12 || n == 14);
      if (!ok)
        throw Error("rig file '" + path + "': " + k.name + " is " + std::to_string(m.rows) + "x" +
                    std::to_string(m.cols) + ", expected " +
                    (k.cols ? std::to_string(k.rows) + "x" + std::to_string(k.cols)
                            : std::string("4, 5, 8, 12 or 14 coefficients")));
      rig.*k.mat = m;
    }
    if (!fs["rms"].empty() && !read_number(fs["rms"], rig.rms))
      throw Error("rig file '" + path + "': rms is not a number");
  } catch (const cv::Exception& e) {
    throw Error("rig file '" + path + "' cannot be read: " + e.err);
  }
  return rig;
}

Rig load_rig(const std::string& path) {
  Rig rig = read_rig(path);
  build_rectify_maps(rig);
  return rig;
}

}  // namespace mxr::stereo
