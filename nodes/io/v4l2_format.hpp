// The pure parts of V4L2 capture (source.v4l2, v4l2.hpp): converting a captured buffer to
// BGR or grey, controls by name as v4l2-ctl writes them, and what a device offers as text.
// None of it touches a device, so all of it is tested without a camera.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/port_types.hpp"

namespace mxr::v4l2 {

// The capture formats source.v4l2 converts: YUYV 4:2:2 and Motion-JPEG to BGR, GREY as is.
enum class CaptureFormat { Yuyv, Mjpeg, Grey };

std::uint32_t fourcc_of(CaptureFormat format);
std::string fourcc_text(std::uint32_t fourcc);  // "YUYV", "MJPG"

// One captured buffer (`bytes` long, rows `stride` bytes apart for YUYV and GREY) into
// `out`: CV_8UC3 BGR for YUYV and MJPEG, CV_8UC1 for GREY, `size` pixels. For YUYV and GREY `out`
// keeps its buffer when it already has that size and type (MJPEG decodes into a new one).
// Returns "" or what is wrong with the buffer.
std::string convert_frame(CaptureFormat format, const std::uint8_t* data, std::size_t bytes, cv::Size size,
                          std::size_t stride, cv::Mat& out);

// A control's name as v4l2-ctl writes it: lower case, each run of other characters one
// underscore, none at the ends ("Exposure, Auto" -> "exposure_auto").
std::string control_name(std::string_view v4l2_name);

struct ControlRequest {
  std::string name;
  std::int64_t value;
};
// The `controls` param: {"exposure_auto": 1, "exposure_absolute": 120}, in the order written
// (so a mode switch such as exposure_auto goes before the value it unlocks). Integer or
// boolean values. Throws mxr::Error naming the entry that is wrong.
std::vector<ControlRequest> parse_controls(const json& controls);

// A control as VIDIOC_QUERY_EXT_CTRL (and VIDIOC_QUERYMENU) describe it.
struct ControlInfo {
  std::uint32_t id = 0;
  std::string name;  // control_name() of the driver's name
  enum class Kind { Integer, Boolean, Menu, Button, Other } kind = Kind::Integer;
  std::int64_t min = 0, max = 0, step = 1, default_value = 0;
  std::vector<std::pair<std::int64_t, std::string>> menu;  // Menu: the valid indices and names
  bool read_only = false;
};
struct ControlSetting {
  std::uint32_t id;
  std::string name;
  std::int64_t value;
};
// The requests matched to the device's controls and checked against their ranges and menus.
// Throws mxr::Error naming each unknown or out-of-range request and listing the controls.
std::vector<ControlSetting> resolve_controls(const std::vector<ControlRequest>& requests,
                                             const std::vector<ControlInfo>& controls);
// One line per control, as v4l2-ctl --list-ctrls-menus would put it, shorter.
std::string describe_controls(const std::vector<ControlInfo>& controls);

// What a device offers for one pixel format (VIDIOC_ENUM_FMT, ENUM_FRAMESIZES,
// ENUM_FRAMEINTERVALS). A discrete size has min == max; a stepwise one a range and step.
struct SizeOffer {
  int min_width = 0, max_width = 0, step_width = 1;
  int min_height = 0, max_height = 0, step_height = 1;
  std::vector<double> fps;      // discrete frame rates, when the device lists them
  double min_fps = 0, max_fps = 0;  // a continuous or stepwise range, when fps is empty
};
struct FormatOffer {
  std::uint32_t fourcc = 0;
  std::string description;
  std::vector<SizeOffer> sizes;
};
struct CaptureRequest {
  CaptureFormat format = CaptureFormat::Yuyv;
  cv::Size size;
  double fps = 0;  // 0 = the device's own
};
// "" when the device offers `request`, else what it lacks followed by everything it offers.
std::string check_request(const std::vector<FormatOffer>& offers, const CaptureRequest& request);
std::string describe_offers(const std::vector<FormatOffer>& offers);

}  // namespace mxr::v4l2
