// The detector and draw nodes take an image.gray8 or an image.bgr8 on one `image` port;
// this reads it and says what arrived when a source sent neither.
#pragma once

#include <opencv2/core.hpp>

#include "runtime/node.hpp"

namespace mxr::marker {

// The cv::Mat on `port`, checked to be CV_8UC1 or CV_8UC3 and not empty; throws mxr::Error
// otherwise.
const cv::Mat& gray_or_bgr_input(const Context& ctx, In<cv::Mat> port);

}  // namespace mxr::marker
