// Disparity images (PNG, and what else imread finds in the bytes) through
// read_image(..., Disparity, scale). Properties: a refused file is an mxr::Error naming
// it; a map that reads is one float channel in which a known disparity is stored value /
// scale > 0 and unknown (stored 0) is NaN, never 0, negative or infinite.
#include <cmath>

#include "fuzz/fuzz.hpp"
#include "nodes/io/image_files.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static mxr::fuzz::InputFile file("disparity.png");
  const std::string& path = file.write(data, size);
  for (const double scale : {1.0, 4.0}) {
    cv::Mat d;
    try {
      d = mxr::read_image(path, mxr::PixelFormat::Disparity, scale);
    } catch (const mxr::Error& e) {
      FUZZ_CHECK(std::string(e.what()).find(path) != std::string::npos, std::string("does not name the file: ") + e.what());
      return 0;
    }
    FUZZ_CHECK(d.type() == CV_32FC1 && !d.empty(), "disparity: one float channel");
    for (auto it = d.begin<float>(); it != d.end<float>(); ++it)
      FUZZ_CHECK(std::isnan(*it) || (std::isfinite(*it) && *it > 0), "disparity: a value that is 0, negative or infinite");
  }
  return 0;
}
