#include "nodes/storage.hpp"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/core/persistence.hpp>

#include "runtime/error.hpp"

namespace mxr {

cv::FileStorage open_storage(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(what + " '" + path + "' cannot be opened: it does not exist");
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error(what + " '" + path + "' is not a valid OpenCV YAML/XML/JSON file: " + e.err);
  } catch (const std::exception& e) {  // the parser's own, such as std::length_error on a mangled key
    throw Error(what + " '" + path + "' is not a valid OpenCV YAML/XML/JSON file: " + e.what());
  }
  if (!fs.isOpened()) throw Error(what + " '" + path + "' is not an OpenCV YAML/XML/JSON file");
  // Keys are looked up in the top-level node, and FileNode asserts where it is no map.
  if (!fs.root().isMap())
    throw Error(what + " '" + path + "' holds no map of keys (such as K1: !!opencv-matrix ...)");
  return fs;
}

bool read_number(const cv::FileNode& node, double& out) {
  if (!node.isInt() && !node.isReal()) return false;
  out = node.isInt() ? static_cast<double>(static_cast<int>(node)) : static_cast<double>(node);
  return true;
}

bool read_matrix(const cv::FileNode& node, cv::Mat& out, std::string& problem) {
  if (node.empty()) {
    problem = "is missing";
    return false;
  }
  const char* not_matrix = "is not an opencv-matrix (rows, cols, dt, data)";
  if (!node.isMap()) {  // FileNode's operator[] asserts on anything else
    problem = not_matrix;
    return false;
  }
  const cv::FileNode rows = node["rows"], cols = node["cols"], dt = node["dt"], data = node["data"];
  if (!rows.isInt() || !cols.isInt() || !dt.isString() || !data.isSeq()) {
    problem = not_matrix;
    return false;
  }
  const int r = static_cast<int>(rows), c = static_cast<int>(cols);
  const std::string type = static_cast<std::string>(dt);
  if (r < 1 || c < 1 || r > kMaxStoredMatrixSide || c > kMaxStoredMatrixSide) {
    problem = "is " + std::to_string(r) + "x" + std::to_string(c) + ", more than " +
              std::to_string(kMaxStoredMatrixSide) + " a side or empty";
    return false;
  }
  if (type.size() != 1 || !std::strchr("ucwsifd", type[0])) {
    problem = "has element type '" + type + "', expected one channel (u, c, w, s, i, f or d)";
    return false;
  }
  if (data.size() != static_cast<std::size_t>(r) * c) {
    problem = "holds " + std::to_string(data.size()) + " values for " + std::to_string(r) + "x" + std::to_string(c);
    return false;
  }
  out.create(r, c, CV_64F);
  int i = 0;
  for (const cv::FileNode& v : data) {
    double x = 0;
    if (!read_number(v, x) || !std::isfinite(x)) {
      problem = "element " + std::to_string(i) + " is not a finite number";
      return false;
    }
    out.at<double>(i / c, i % c) = x;
    ++i;
  }
  return true;
}

}  // namespace mxr
