#include "nodes/storage.hpp"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <opencv2/core/persistence.hpp>

#include "runtime/error.hpp"

namespace mxr {
namespace {

// OpenCV 4.6's YAML parser never returns on some malformed files. After a document it skips
// three characters, taken to be "..." or "---", and then loops for ever on a '-' that does
// not begin "---" (YAMLParser::parse). A document ends at "..." or at a line indented less
// than its root collection, so such a file is refused before the parser sees it when:
// a line is indented less than its document's first key and is not "..."; after "..." comes
// anything but "---", a directive or the end; "---" comes before an open document ended
// with "..."; "---" or "..." run on into other text. Files OpenCV writes do none of that. Found by fuzzing: fuzz/regressions/rig/yaml_*_loops.yml.
void refuse_yaml_opencv_loops_on(const std::string& text, const std::string& path, const std::string& what) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line.rfind("%YAML", 0) != 0) return;  // not YAML to OpenCV
  const auto refuse = [&](int n, const std::string& why) {
    throw Error(what + " '" + path + "' line " + std::to_string(n) + ": " + why + ": not YAML");
  };
  int root = -1;       // the current document's first key's indentation; -1 before it
  bool ended = false;  // after "...": only "---", a directive or the end may follow
  for (int n = 2; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#') continue;
    const int indent = static_cast<int>(first);
    if (line.compare(0, 3, "---") == 0) {
      const std::size_t content = line.find_first_not_of(' ', 3);
      if (content == 3) refuse(n, "\"---\" runs on into \"" + line.substr(0, 16) + "\"");
      // OpenCV takes a "---" that ends an open document for its end and wants another "---".
      if (root >= 0) refuse(n, "a document must end with \"...\" before \"---\" starts the next");
      ended = false;
      root = content == std::string::npos || line[content] == '#' ? -1 : static_cast<int>(content);
      continue;
    }
    if (line.compare(first, 3, "...") == 0 && (root < 0 || indent <= root)) {
      const std::size_t after = line.find_first_not_of(' ', first + 3);
      if (after != std::string::npos && line[after] != '#') refuse(n, "\"...\" runs on into other text");
      ended = true;
      root = -1;
      continue;
    }
    if (line[0] == '%' && root < 0) continue;  // a directive, before a document's keys
    if (ended) refuse(n, "after \"...\" a document must start with \"---\"");
    if (root < 0) root = indent;
    if (indent < root)
      refuse(n, "indented by " + std::to_string(indent) + ", less than the document's first key (" +
                    std::to_string(root) + ")");
  }
}

}  // namespace

cv::FileStorage open_storage(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(what + " '" + path + "' cannot be opened: it does not exist");
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // OpenCV's parsers read lines as C strings: a NUL byte ends a line early for them (and
  // '<?xml n=' NUL ... crashed its XML parser: fuzz/regressions/rig/xml_nul_byte_segv.xml).
  if (text.rfind("\x1f\x8b", 0) == 0)  // OpenCV would inflate it and parse it unguarded
    throw Error(what + " '" + path + "' is gzip-compressed: mxr reads these files as text, gunzip it first");
  if (const std::size_t nul = text.find('\0'); nul != std::string::npos)
    throw Error(what + " '" + path + "' holds a NUL byte at offset " + std::to_string(nul) + ": not a text file");
  // Its XML parser dereferences null where a tag's attribute has '=' and then only space to
  // the end of the file ('<?xml n=': fuzz/regressions/rig/xml_attribute_cut_at_end_segv.xml).
  if (const std::size_t start = text.find_first_not_of(" \t\r\n"); start != std::string::npos &&
      text.compare(start, 5, "<?xml") == 0 && text[text.find_last_not_of(" \t\r\n")] == '=')
    throw Error(what + " '" + path + "' ends inside a tag, at an attribute's '=' with no value: not XML");
  refuse_yaml_opencv_loops_on(text, path, what);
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
