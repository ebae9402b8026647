// PFM (Middlebury float disparity) through read_pfm and read_image(..., Disparity).
// Properties: a refused file is an mxr::Error naming it; a map that reads is written and
// read back bit for bit, and as disparity holds no infinity (unknown is NaN).
#include <cmath>
#include <cstring>

#include "fuzz/fuzz.hpp"
#include "nodes/io/image_files.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static mxr::fuzz::InputFile file("disparity.pfm"), copy("again.pfm");
  const std::string& path = file.write(data, size);
  cv::Mat m;
  try {
    m = mxr::read_pfm(path);
  } catch (const mxr::Error& e) {
    FUZZ_CHECK(std::string(e.what()).find(path) != std::string::npos, std::string("does not name the file: ") + e.what());
    return 0;
  }
  mxr::write_pfm(copy.path(), m);
  const cv::Mat back = mxr::read_pfm(copy.path());
  FUZZ_CHECK(back.size() == m.size() && back.type() == m.type() && m.isContinuous() && back.isContinuous() &&
                 std::memcmp(back.data, m.data, m.total() * m.elemSize()) == 0,
             "PFM: written and read back, the data differs");
  if (m.channels() == 1) {
    const cv::Mat d = mxr::read_image(path, mxr::PixelFormat::Disparity);
    FUZZ_CHECK(d.type() == CV_32FC1 && d.size() == m.size(), "disparity: one float channel of the file's size");
    for (auto it = d.begin<float>(); it != d.end<float>(); ++it) FUZZ_CHECK(!std::isinf(*it), "disparity: infinity left in");
  }
  return 0;
}
