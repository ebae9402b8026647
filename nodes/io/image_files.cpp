#include "nodes/io/image_files.hpp"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "runtime/error.hpp"

namespace mxr {

namespace fs = std::filesystem;

std::string format_frame_path(const std::string& pattern, std::int64_t n) {
  if (pattern.find('%') == std::string::npos) {
    fs::path p(pattern);
    return (p.parent_path() / (p.stem().string() + "_" + std::to_string(n) + p.extension().string())).string();
  }
  std::vector<char> buf(pattern.size() + 32);
  std::snprintf(buf.data(), buf.size(), pattern.c_str(), static_cast<long long>(n));
  return buf.data();
}

std::vector<std::string> list_files(const std::string& pattern, int first) {
  std::vector<std::string> files;
  if (pattern.find_first_of("*?[") != std::string::npos) {
    glob_t g{};
    if (::glob(pattern.c_str(), 0, nullptr, &g) == 0)
      for (std::size_t i = 0; i < g.gl_pathc; ++i) files.emplace_back(g.gl_pathv[i]);
    ::globfree(&g);
    std::sort(files.begin(), files.end());
  } else if (pattern.find('%') != std::string::npos) {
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
  std::string magic;
  int w = 0, h = 0;
  double scale = 0;
  in >> magic >> w >> h >> scale;
  in.get();  // the single whitespace before the data
  if ((magic != "Pf" && magic != "PF") || w <= 0 || h <= 0 || scale == 0)
    throw Error("'" + path + "' is not a PFM file (bad header)");
  int channels = magic == "PF" ? 3 : 1;
  cv::Mat m(h, w, CV_32FC(channels));
  // PFM rows go bottom to top; scale < 0 means little-endian (all we write or meet).
  for (int r = h - 1; r >= 0; --r)
    in.read(reinterpret_cast<char*>(m.ptr<float>(r)), static_cast<std::streamsize>(w) * channels * 4);
  if (!in) throw Error("'" + path + "' is truncated (PFM data shorter than " + std::to_string(w) + "x" + std::to_string(h) + ")");
  if (scale > 0) throw Error("'" + path + "' is a big-endian PFM, which mxr does not read");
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
    cv::Mat raw = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
    if (raw.empty()) throw Error("'" + path + "' is not an image OpenCV can read");
    raw.convertTo(d, CV_32F, 1.0 / scale);
    d.setTo(std::numeric_limits<float>::quiet_NaN(), raw == 0);
    return d;
  }
  cv::Mat m = cv::imread(path, format == PixelFormat::Bgr8 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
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
