#include "tools/graphrun/serve_preview.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace mxr::serve {

namespace {

constexpr int kMaxWidth = 640;  // previews are for looking, not for measuring
constexpr int kJpegQuality = 80;

// One channel of floats (the z of a point map) scaled over its finite values and
// colourised (turbo: near = red for disparity, as in the papers); invalid pixels black.
cv::Mat colourised(const cv::Mat& m) {
  cv::Mat f;
  if (m.channels() == 3) cv::extractChannel(m, f, 2);
  else if (m.channels() == 1) f = m;
  else cv::extractChannel(m, f, 0);
  f.convertTo(f, CV_32F);
  cv::Mat valid = (f == f) & (f > -1e30) & (f < 1e30);  // NaN fails f == f
  double lo = 0, hi = 0;
  cv::minMaxLoc(f, &lo, &hi, nullptr, nullptr, valid);
  cv::Mat grey;
  f.convertTo(grey, CV_8U, hi > lo ? 255.0 / (hi - lo) : 0, hi > lo ? -lo * 255.0 / (hi - lo) : 0);
  cv::Mat out;
  cv::applyColorMap(grey, out, cv::COLORMAP_TURBO);
  out.setTo(cv::Scalar::all(0), ~valid);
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
