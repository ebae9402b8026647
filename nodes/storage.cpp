#include "nodes/storage.hpp"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/core/persistence.hpp>

#include "runtime/error.hpp"

namespace mxr {
namespace {

// OpenCV 4.6's YAML parser never returns on a line indented less than the keys of the
// document's root and holding "---" after other text ('%YAML:1.0', '   s:0', ' x---':
// fuzz/regressions/rig/yaml_dedent_below_root_loops.yml; with more directives before the
// keys: yaml_directives_then_dedent_loops.yml). Such a line is not YAML (a block
// mapping's keys share one indentation; "---" and "..." mark documents at column 0), so it
// is refused before the parser sees it. Files OpenCV writes keep their keys at column 0.
void refuse_dedent_below_root(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.rfind("%YAML", 0) != 0) return;  // not YAML to OpenCV
  int root = -1;  // the current document's first key's indentation
  for (int n = 2; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#') continue;
    if (line == "---" || line == "...") {
      root = -1;
      continue;
    }
    if (root < 0 && line[0] == '%') continue;  // a directive, before the document's keys
    const int indent = static_cast<int>(first);
    if (root < 0) root = indent;
    if (indent < root)
      throw Error(what + " '" + path + "' line " + std::to_string(n) + ": indented by " + std::to_string(indent) +
                  ", less than the document's first key (" + std::to_string(root) + "): not YAML");
  }
}

}  // namespace

cv::FileStorage open_storage(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(what + " '" + path + "' cannot be opened: it does not exist");
  refuse_dedent_below_root(path, what);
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
