#include "nodes/io/image_files.hpp"

#include <glob.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <optional>
#include <string_view>
#include <opencv2/core/check.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "runtime/error.hpp"

namespace mxr {

namespace fs = std::filesystem;

namespace {

// True when OpenCV would hand the file to its DICOM reader (GDCM): "DICM" at byte 128 and
// no PNG or JPEG signature before it. GDCM asserts on malformed data, aborting the process
// (fuzz/regressions/png/dicom_magic_in_png.png), and no mxr input is a DICOM image.
bool dicom_file(const std::string& path) {
  char head[132] = {};
  std::ifstream in(path, std::ios::binary);
  if (!in.read(head, sizeof head)) return false;
  const bool png = std::string_view(head, 8) == "\x89PNG\r\n\x1a\n";
  const bool jpeg = std::string_view(head, 3) == "\xff\xd8\xff";
  return !png && !jpeg && std::string_view(head + 128, 4) == "DICM";
}

// cv::imread, with a file whose header lies (a size over OpenCV's limit) an Error naming it
// instead of OpenCV's exception.
cv::Mat imread_checked(const std::string& path, int flags) {
  if (dicom_file(path))
    throw Error("'" + path + "' is a DICOM file (\"DICM\" at byte 128), which mxr does not read");
  try {
    return cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw Error("'" + path + "' is not an image OpenCV can read: " + e.err);
  }
}

// A frame pattern's one integer conversion ("%d", "%06d", "%-4i"), between `begin` and
// `end`, and the printf format mxr writes for it; "%%" elsewhere is a percent sign.
struct FrameConversion {
  std::size_t begin = 0, end = 0;
  std::string format;  // "%06lld": built here, never the user's text, so snprintf is safe
};

constexpr int kMaxFrameWidth = 32;

// The conversion, or "" in `problem` and nothing where the pattern has none, more than
// one, or one that is not an integer's (snprintf would read its argument as another type).
std::optional<FrameConversion> frame_conversion(const std::string& pattern, std::string& problem) {
  std::optional<FrameConversion> found;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    FrameConversion c;
    c.begin = i++;
    std::string flags;
    while (i < pattern.size() && (pattern[i] == '0' || pattern[i] == '-')) flags += pattern[i++];
    int width = 0;
    while (i < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[i])) && width <= kMaxFrameWidth)
      width = width * 10 + (pattern[i++] - '0');
    if (i >= pattern.size() || (pattern[i] != 'd' && pattern[i] != 'i' && pattern[i] != 'u') || width > kMaxFrameWidth) {
      problem = "pattern \"" + pattern + "\": % must start an integer conversion such as %06d (width at most " +
                std::to_string(kMaxFrameWidth) + "); write %% for a percent sign";
      return std::nullopt;
    }
    if (found) {
      problem = "pattern \"" + pattern + "\": more than one % conversion; the frame number goes in one";
      return std::nullopt;
    }
    c.end = i + 1;
    c.format = "%" + flags + (width ? std::to_string(width) : "") + "lld";
    found = c;
  }
  if (!found) problem = "pattern \"" + pattern + "\": no % conversion for the frame number (such as %06d)";
  return found;
}

std::string unescape_percent(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    out += s[i];
    if (s[i] == '%' && i + 1 < s.size() && s[i + 1] == '%') ++i;
  }
  return out;
}

bool is_glob(const std::string& pattern) { return pattern.find_first_of("*?[") != std::string::npos; }

}  // namespace

std::string frame_pattern_problem(const std::string& pattern, bool glob) {
  if ((glob && is_glob(pattern)) || pattern.find('%') == std::string::npos) return "";
  std::string problem;
  frame_conversion(pattern, problem);
  return problem;
}

std::string format_frame_path(const std::string& pattern, std::int64_t n) {
  if (pattern.find('%') == std::string::npos) {
    fs::path p(pattern);
    return (p.parent_path() / (p.stem().string() + "_" + std::to_string(n) + p.extension().string())).string();
  }
  std::string problem;
  const std::optional<FrameConversion> c = frame_conversion(pattern, problem);
  if (!c) throw Error(problem);
  char number[kMaxFrameWidth + 32];
  std::snprintf(number, sizeof number, c->format.c_str(), static_cast<long long>(n));
  return unescape_percent(pattern.substr(0, c->begin)) + number + unescape_percent(pattern.substr(c->end));
}

std::vector<std::string> list_files(const std::string& pattern, int first) {
  std::vector<std::string> files;
  if (is_glob(pattern)) {
    glob_t g{};
    if (::glob(pattern.c_str(), 0, nullptr, &g) == 0)
      for (std::size_t i = 0; i < g.gl_pathc; ++i) files.emplace_back(g.gl_pathv[i]);
    ::globfree(&g);
    std::sort(files.begin(), files.end());
  } else if (pattern.find('%') != std::string::npos) {
    if (std::string problem = frame_pattern_problem(pattern, false); !problem.empty()) throw Error(problem);
    for (std::int64_t i = first;; ++i) {
      std::string path = format_frame_path(pattern, i);
      if (!fs::exists(path)) break;
      files.push_back(path);
    }
  } else if (fs::exists(pattern)) {
    files.push_back(pattern);
  }
  if (files.empty()) throw Error("no files match '" + pattern + "'");
  return files;
}

cv::Mat read_pfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open '" + path + "'");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0);
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  in >> std::setw(3) >> magic >> w >> h >> scale;
  const bool header = in && (magic == "Pf" || magic == "PF") && w > 0 && h > 0 && std::isfinite(scale) && scale != 0;
  in.get();  // the single whitespace before the data
  if (!header || !in) throw Error("'" + path + "' is not a PFM file (bad header)");
  if (scale > 0) throw Error("'" + path + "' is a big-endian PFM, which mxr does not read");
  const int channels = magic == "PF" ? 3 : 1;
  // Checked before allocating: a header may claim any size.
  const std::int64_t row = static_cast<std::int64_t>(w) * channels * 4;
  if (static_cast<std::int64_t>(h) > (size - in.tellg()) / row)
    throw Error("'" + path + "' is truncated (PFM data shorter than " + std::to_string(w) + "x" +
                std::to_string(h) + (channels == 3 ? "x3" : "") + " floats)");
  cv::Mat m(h, w, CV_32FC(channels));
  // PFM rows go bottom to top; scale < 0 means little-endian (all we write or meet).
  for (int r = h - 1; r >= 0; --r) in.read(reinterpret_cast<char*>(m.ptr<float>(r)), row);
  if (!in) throw Error("'" + path + "' cannot be read to its end");
  return m;
}

void write_pfm(const std::string& path, const cv::Mat& image) {
  CV_Assert(image.depth() == CV_32F && (image.channels() == 1 || image.channels() == 3));
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error("cannot write '" + path + "'");
  out << (image.channels() == 3 ? "PF" : "Pf") << "\n" << image.cols << " " << image.rows << "\n-1\n";
  for (int r = image.rows - 1; r >= 0; --r)
    out.write(reinterpret_cast<const char*>(image.ptr<float>(r)),
              static_cast<std::streamsize>(image.cols) * image.channels() * 4);
  if (!out) throw Error("cannot write '" + path + "'");
}

cv::Mat read_image(const std::string& path, PixelFormat format, double scale) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error("file '" + path + "' does not exist");
  if (fs::file_size(path, ec) == 0) throw Error("file '" + path + "' is empty");
  bool pfm = fs::path(path).extension() == ".pfm";
  if (format == PixelFormat::Disparity) {
    cv::Mat d;
    if (pfm) {
      d = read_pfm(path);
      if (d.channels() != 1) throw Error("'" + path + "': expected a 1-channel PFM, got 3 channels");
      // Middlebury marks unknown disparity with inf.
      d.forEach<float>([](float& v, const int*) {
        if (!std::isfinite(v)) v = std::numeric_limits<float>::quiet_NaN();
      });
      return d;
    }
    cv::Mat raw = imread_checked(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
    if (raw.empty()) throw Error("'" + path + "' is not an image OpenCV can read");
    // imread goes by the bytes, not the name: a float map (PFM, EXR) has no "0 = unknown".
    if (raw.depth() != CV_8U && raw.depth() != CV_16U)
      throw Error("'" + path + "': a disparity image holds 8- or 16-bit values (PNG), got " +
                  cv::depthToString(raw.depth()) + " (float maps are read from .pfm files)");
    raw.convertTo(d, CV_32F, 1.0 / scale);
    d.setTo(std::numeric_limits<float>::quiet_NaN(), raw == 0);
    return d;
  }
  cv::Mat m = imread_checked(path, format == PixelFormat::Bgr8 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw Error("'" + path + "' is not an image OpenCV can read");
  return m;
}

void write_image(const std::string& path, const cv::Mat& image, double scale) {
  if (image.empty()) throw Error("cannot write an empty image to '" + path + "'");
  bool pfm = fs::path(path).extension() == ".pfm";
  bool ok = true;
  if (image.depth() == CV_32F || image.depth() == CV_64F) {
    cv::Mat f;
    image.convertTo(f, CV_32F);
    if (pfm) return write_pfm(path, f);
    // Invalid (NaN) and negative values are stored as 0, "unknown".
    cv::patchNaNs(f, 0);
    cv::max(f, 0, f);
    cv::Mat u16;
    f.convertTo(u16, CV_16U, scale);
    ok = cv::imwrite(path, u16);
  } else {
    if (pfm) throw Error("'" + path + "': PFM holds float images, got an 8-bit one");
    ok = cv::imwrite(path, image);
  }
  if (!ok) throw Error("cannot write '" + path + "'");
}

}  // namespace mxr
