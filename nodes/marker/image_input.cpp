#include "nodes/marker/image_input.hpp"

#include <string>

namespace mxr::marker {

const cv::Mat& gray_or_bgr_input(const Context& ctx, In<cv::Mat> port) {
  const cv::Mat& m = ctx.in(port);
  if (m.type() != CV_8UC1 && m.type() != CV_8UC3)
    throw Error(std::string("input '") + port.name +
                "' expects CV_8UC1 (image.gray8) or CV_8UC3 (image.bgr8), got type " +
                std::to_string(m.type()) + " with " + std::to_string(m.channels()) + " channels");
  if (m.empty()) throw Error(std::string("input '") + port.name + "' is an empty image");
  return m;
}

}  // namespace mxr::marker
