#include "tools/graphrun/serve_preview.hpp"

#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/stereo/depth.hpp"

namespace mxr::serve {

namespace {

constexpr int kMaxWidth = 640;  // previews are for looking, not for measuring
constexpr int kJpegQuality = 80;

// One channel of floats (the z of a point map) over the frame's finite range, as
// stereo.colorize draws disparity (turbo: near = red); invalid pixels black.
cv::Mat colourised(const cv::Mat& m) {
  cv::Mat f;
  cv::extractChannel(m, f, m.channels() == 3 ? 2 : 0);
  f.convertTo(f, CV_32F);
  f.setTo(std::numeric_limits<float>::quiet_NaN(), cv::abs(f) > std::numeric_limits<float>::max());  // inf
  double lo = 0, hi = 0;
  cv::minMaxLoc(f, &lo, &hi, nullptr, nullptr, f == f);  // NaN fails f == f
  cv::Mat scaled, valid, out;
  stereo::colorize_disparity(f, lo, hi, cv::COLORMAP_TURBO, scaled, valid, out);
  return out;
}

cv::Mat viewable(const cv::Mat& m) {
  if (m.depth() == CV_8U && (m.channels() == 1 || m.channels() == 3)) return m;
  if (m.depth() == CV_8U && m.channels() == 4) {
    cv::Mat bgr;
    cv::cvtColor(m, bgr, cv::COLOR_BGRA2BGR);
    return bgr;
  }
  return colourised(m);
}

}  // namespace

PreviewBody preview_body(const Packet& packet, const PortType* type) {
  if (packet.holds<cv::Mat>()) {
    const cv::Mat& m = packet.get<cv::Mat>();
    if (m.empty() || m.dims != 2) return {"application/json", json({{"empty", true}}).dump()};
    cv::Mat view = viewable(m);
    if (view.cols > kMaxWidth)
      cv::resize(view, view, cv::Size(kMaxWidth, view.rows * kMaxWidth / view.cols), 0, 0, cv::INTER_AREA);
    std::vector<uchar> jpeg;
    cv::imencode(".jpg", view, jpeg, {cv::IMWRITE_JPEG_QUALITY, kJpegQuality});
    return {"image/jpeg", std::string(jpeg.begin(), jpeg.end())};
  }
  if (type && type->to_json && type->cpp_type == std::type_index(packet.type()))
    return {"application/json", type->to_json(packet).dump()};
  return {"application/json", json({{"error", "no view for this value's C++ type"}, {"cpp_type", packet.type().name()}}).dump()};
}

}  // namespace mxr::serve
