#include "nodes/io/v4l2_format.hpp"

#include <linux/videodev2.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "runtime/error.hpp"

namespace mxr::v4l2 {

std::uint32_t fourcc_of(CaptureFormat format) {
  switch (format) {
    case CaptureFormat::Yuyv: return V4L2_PIX_FMT_YUYV;
    case CaptureFormat::Mjpeg: return V4L2_PIX_FMT_MJPEG;
    case CaptureFormat::Grey: return V4L2_PIX_FMT_GREY;
  }
  return 0;
}

std::string fourcc_text(std::uint32_t fourcc) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    s += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

namespace {

std::string size_text(cv::Size s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

std::string fps_text(double fps) {
  std::ostringstream o;
  o << std::round(fps * 1000) / 1000;
  return o.str();
}

}  // namespace

std::string convert_frame(CaptureFormat format, const std::uint8_t* data, std::size_t bytes, cv::Size size,
                          std::size_t stride, cv::Mat& out) {
  if (format == CaptureFormat::Mjpeg) {
    if (bytes == 0) return "an empty MJPEG frame";
    // Only a JPEG goes to imdecode, which picks its decoder by the bytes: a corrupt frame
    // could otherwise reach one that aborts (GDCM, on "DICM" at byte 128).
    if (bytes < 3 || data[0] != 0xff || data[1] != 0xd8 || data[2] != 0xff)
      return "an MJPEG frame of " + std::to_string(bytes) + " bytes that does not start as a JPEG (FF D8 FF)";
    // The Mat header does not own `data`; imdecode only reads it.
    cv::Mat encoded(1, static_cast<int>(bytes), CV_8UC1, const_cast<std::uint8_t*>(data));
    // Not imdecode(.., &out): OpenCV 4.6 returns `out` unchanged, not empty, when decoding fails.
    cv::Mat decoded = cv::imdecode(encoded, cv::IMREAD_COLOR);
    if (decoded.empty()) return "an MJPEG frame of " + std::to_string(bytes) + " bytes that does not decode";
    if (decoded.size() != size)
      return "an MJPEG frame of " + size_text(decoded.size()) + ", not the " + size_text(size) + " asked for";
    out = decoded;
    return "";
  }
  std::size_t row_bytes = static_cast<std::size_t>(size.width) * (format == CaptureFormat::Yuyv ? 2 : 1);
  if (stride < row_bytes) return "a line of " + std::to_string(stride) + " bytes, less than " + std::to_string(row_bytes);
  std::size_t need = stride * static_cast<std::size_t>(size.height - 1) + row_bytes;
  if (bytes < need)
    return "a " + size_text(size) + " " + (format == CaptureFormat::Yuyv ? "YUYV" : "GREY") + " frame of " +
           std::to_string(bytes) + " bytes, " + std::to_string(need) + " needed";
  auto* pixels = const_cast<std::uint8_t*>(data);
  if (format == CaptureFormat::Yuyv) {
    out.create(size, CV_8UC3);
    cv::cvtColor(cv::Mat(size, CV_8UC2, pixels, stride), out, cv::COLOR_YUV2BGR_YUYV);
  } else {
    out.create(size, CV_8UC1);
    cv::Mat(size, CV_8UC1, pixels, stride).copyTo(out);
  }
  return "";
}

std::string control_name(std::string_view v4l2_name) {
  std::string s;
  bool gap = false;
  for (char c : v4l2_name) {
    auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u)) {
      if (gap) s += '_';
      gap = false;
      s += static_cast<char>(std::tolower(u));
    } else if (!s.empty()) {
      gap = true;
    }
  }
  return s;
}

std::vector<ControlRequest> parse_controls(const json& controls) {
  if (!controls.is_object())
    throw Error("controls: expected an object of control name: integer, got " + controls.dump());
  std::vector<ControlRequest> out;
  for (const auto& [name, value] : controls.items()) {
    if (name.empty() || control_name(name) != name) {
      std::string fixed = control_name(name);
      throw Error("controls: '" + name + "' is not a control name as v4l2-ctl writes them (lower case, underscores)" +
                  (fixed.empty() ? std::string() : ": did you mean '" + fixed + "'?"));
    }
    std::int64_t v = 0;
    if (value.is_boolean()) {
      v = value.get<bool>() ? 1 : 0;
    } else if (value.is_number_integer()) {
      v = value.get<std::int64_t>();
    } else if (value.is_number_float() && std::floor(value.get<double>()) == value.get<double>()) {
      v = static_cast<std::int64_t>(value.get<double>());
    } else {
      throw Error("controls: '" + name + "' expects an integer or a boolean, got " + value.dump());
    }
    out.push_back({name, v});
  }
  return out;
}

namespace {

std::string describe_control(const ControlInfo& c) {
  std::string s = c.name;
  switch (c.kind) {
    case ControlInfo::Kind::Integer:
      s += " (int) " + std::to_string(c.min) + ".." + std::to_string(c.max);
      if (c.step > 1) s += " step " + std::to_string(c.step);
      break;
    case ControlInfo::Kind::Boolean: s += " (bool) 0..1"; break;
    case ControlInfo::Kind::Menu:
      s += " (menu)";
      for (std::size_t i = 0; i < c.menu.size(); ++i)
        s += (i ? ", " : " ") + std::to_string(c.menu[i].first) + ": " + c.menu[i].second;
      break;
    case ControlInfo::Kind::Button: s += " (button)"; break;
    case ControlInfo::Kind::Other: s += " (not settable by source.v4l2)"; break;
  }
  s += " default " + std::to_string(c.default_value);
  if (c.read_only) s += " read-only";
  return s;
}

// "" when `value` is a value `c` takes, else why not.
std::string check_value(const ControlInfo& c, std::int64_t value) {
  if (c.read_only) return "is read-only";
  if (c.kind == ControlInfo::Kind::Other) return "is of a type source.v4l2 does not set";
  if (c.kind == ControlInfo::Kind::Menu) {
    for (const auto& [index, name] : c.menu)
      if (index == value) return "";
    return "has no menu item " + std::to_string(value);
  }
  if (value < c.min || value > c.max)
    return "takes " + std::to_string(c.min) + ".." + std::to_string(c.max) + ", got " + std::to_string(value);
  if (c.step > 1 && (value - c.min) % c.step != 0)
    return "takes steps of " + std::to_string(c.step) + " from " + std::to_string(c.min) + ", got " + std::to_string(value);
  return "";
}

}  // namespace

std::vector<ControlSetting> resolve_controls(const std::vector<ControlRequest>& requests,
                                             const std::vector<ControlInfo>& controls) {
  std::vector<ControlSetting> out;
  std::string problems;
  for (const ControlRequest& r : requests) {
    auto it = std::find_if(controls.begin(), controls.end(), [&](const ControlInfo& c) { return c.name == r.name; });
    if (it == controls.end()) {
      problems += "\n  '" + r.name + "': the device has no such control";
      continue;
    }
    std::string why = check_value(*it, r.value);
    if (!why.empty()) {
      problems += "\n  '" + r.name + "' " + why;
      continue;
    }
    out.push_back({it->id, r.name, r.value});
  }
  if (!problems.empty())
    throw Error("controls:" + problems + "\nthe device's controls:\n" + describe_controls(controls));
  return out;
}

std::string describe_controls(const std::vector<ControlInfo>& controls) {
  if (controls.empty()) return "  (none)";
  std::string s;
  for (const ControlInfo& c : controls) s += (s.empty() ? "  " : "\n  ") + describe_control(c);
  return s;
}

namespace {

bool size_fits(const SizeOffer& o, cv::Size s) {
  auto fits = [](int v, int lo, int hi, int step) { return v >= lo && v <= hi && (v - lo) % std::max(step, 1) == 0; };
  return fits(s.width, o.min_width, o.max_width, o.step_width) && fits(s.height, o.min_height, o.max_height, o.step_height);
}

bool fps_fits(const SizeOffer& o, double fps) {
  if (fps <= 0) return true;
  auto close = [&](double f) { return std::abs(f - fps) <= 0.005 * fps; };
  if (!o.fps.empty()) return std::any_of(o.fps.begin(), o.fps.end(), close);
  if (o.max_fps <= 0) return true;  // the device states no rates for this size
  return fps >= o.min_fps * 0.995 && fps <= o.max_fps * 1.005;
}

std::string describe_size(const SizeOffer& o) {
  std::string s;
  if (o.min_width == o.max_width && o.min_height == o.max_height)
    s = std::to_string(o.min_width) + "x" + std::to_string(o.min_height);
  else
    s = std::to_string(o.min_width) + ".." + std::to_string(o.max_width) + " (step " + std::to_string(o.step_width) +
        ") x " + std::to_string(o.min_height) + ".." + std::to_string(o.max_height) + " (step " +
        std::to_string(o.step_height) + ")";
  if (!o.fps.empty()) {
    s += " at";
    for (std::size_t i = 0; i < o.fps.size(); ++i) s += (i ? ", " : " ") + fps_text(o.fps[i]);
    s += " fps";
  } else if (o.max_fps > 0) {
    s += " at " + fps_text(o.min_fps) + ".." + fps_text(o.max_fps) + " fps";
  }
  return s;
}

std::string format_name(CaptureFormat f) {
  switch (f) {
    case CaptureFormat::Yuyv: return "YUYV";
    case CaptureFormat::Mjpeg: return "MJPEG";
    case CaptureFormat::Grey: return "GREY";
  }
  return "";
}

}  // namespace

std::string describe_offers(const std::vector<FormatOffer>& offers) {
  if (offers.empty()) return "  (no capture formats)";
  std::string s;
  for (const FormatOffer& f : offers) {
    s += (s.empty() ? "  " : "\n  ") + fourcc_text(f.fourcc) + " (" + f.description + ")";
    for (const SizeOffer& o : f.sizes) s += "\n    " + describe_size(o);
  }
  return s;
}

std::string check_request(const std::vector<FormatOffer>& offers, const CaptureRequest& request) {
  std::uint32_t want = fourcc_of(request.format);
  auto f = std::find_if(offers.begin(), offers.end(), [&](const FormatOffer& o) { return o.fourcc == want; });
  std::string lack;
  if (f == offers.end()) {
    lack = "no " + format_name(request.format) + " (" + fourcc_text(want) + ") capture";
  } else {
    bool sized = false;
    for (const SizeOffer& o : f->sizes) {
      if (!size_fits(o, request.size)) continue;
      sized = true;
      if (fps_fits(o, request.fps)) return "";
    }
    if (!f->sizes.empty() && !sized)
      lack = "no " + format_name(request.format) + " at " + size_text(request.size);
    else if (f->sizes.empty())
      return "";  // the driver lists no sizes: VIDIOC_S_FMT says what it takes
    else
      lack = "no " + format_name(request.format) + " " + size_text(request.size) + " at " + fps_text(request.fps) + " fps";
  }
  return "the device offers " + lack + "; it offers:\n" + describe_offers(offers);
}

}  // namespace mxr::v4l2
