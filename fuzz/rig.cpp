// Rig and camera files (cv::FileStorage YAML / XML / JSON, told apart by content): the
// input is read as a stereo rig (stereo.rectify's `rig`) and as a camera (the marker
// nodes' `camera`). Properties: a file that is refused is refused with an mxr::Error naming
// it; a rig that reads is written and read back unchanged, and small ones build their
// rectification maps; a camera has a positive focal length and 0, 4, 5, 8, 12 or 14
// distortion coefficients.
#include <opencv2/core.hpp>

#include "fuzz/fuzz.hpp"
#include "nodes/camera_model.hpp"
#include "nodes/stereo/calibrate.hpp"
#include "nodes/stereo/rig_io.hpp"
#include "runtime/error.hpp"

namespace {

bool equal(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

void check_rig(const std::string& path) {
  mxr::Rig rig;
  try {
    rig = mxr::stereo::read_rig(path);
  } catch (const mxr::Error& e) {
    FUZZ_CHECK(std::string(e.what()).find(path) != std::string::npos, std::string("does not name the file: ") + e.what());
    return;
  }
  static mxr::fuzz::InputFile copy("rig_again.yml");
  mxr::stereo::save_rig(copy.path(), rig);
  const mxr::Rig back = mxr::stereo::read_rig(copy.path());
  FUZZ_CHECK(back.image_size == rig.image_size && back.rms == rig.rms, "rig: size or rms changed");
  for (auto m : {&mxr::Rig::K1, &mxr::Rig::D1, &mxr::Rig::K2, &mxr::Rig::D2, &mxr::Rig::R, &mxr::Rig::T,
                 &mxr::Rig::E, &mxr::Rig::F, &mxr::Rig::R1, &mxr::Rig::R2, &mxr::Rig::P1, &mxr::Rig::P2,
                 &mxr::Rig::Q})
    FUZZ_CHECK(equal(rig.*m, back.*m), "rig: a matrix changed on the round trip");
  // Maps take 12 bytes a pixel: only small rigs, so that a run stays fast.
  if (rig.image_size.area() <= 64 * 64) {
    mxr::stereo::build_rectify_maps(rig);
    FUZZ_CHECK(rig.map1x.size() == rig.image_size && rig.map2x.size() == rig.image_size, "rig: maps of the image size");
  }
}

void check_camera(const std::string& path) {
  try {
    const mxr::CameraModel cam = mxr::read_camera_file(path);
    const int n = cam.D.cols;
    FUZZ_CHECK(cam.valid(), "camera: no positive focal length");
    FUZZ_CHECK(cam.D.empty() || (cam.D.rows == 1 && (n == 4 || n == 5 || n == 8 || n == 12 || n == 14)),
               "camera: distortion of " + std::to_string(n) + " coefficients");
  } catch (const mxr::Error& e) {
    FUZZ_CHECK(std::string(e.what()).find(path) != std::string::npos, std::string("does not name the file: ") + e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static mxr::fuzz::InputFile file("rig.yml");
  file.write(data, size);
  check_rig(file.path());
  check_camera(file.path());
  return 0;
}
