#include "nodes/marker/aruco_detector.hpp"

#include <opencv2/imgproc.hpp>
#include <utility>

#include "nodes/marker/border.hpp"
#include "runtime/error.hpp"

namespace mxr::marker {

namespace {

const std::vector<std::pair<std::string, int>>& dictionary_table() {
  using namespace cv::aruco;
  static const std::vector<std::pair<std::string, int>> table{
      {"DICT_4X4_50", DICT_4X4_50},
      {"DICT_4X4_100", DICT_4X4_100},
      {"DICT_4X4_250", DICT_4X4_250},
      {"DICT_4X4_1000", DICT_4X4_1000},
      {"DICT_5X5_50", DICT_5X5_50},
      {"DICT_5X5_100", DICT_5X5_100},
      {"DICT_5X5_250", DICT_5X5_250},
      {"DICT_5X5_1000", DICT_5X5_1000},
      {"DICT_6X6_50", DICT_6X6_50},
      {"DICT_6X6_100", DICT_6X6_100},
      {"DICT_6X6_250", DICT_6X6_250},
      {"DICT_6X6_1000", DICT_6X6_1000},
      {"DICT_7X7_50", DICT_7X7_50},
      {"DICT_7X7_100", DICT_7X7_100},
      {"DICT_7X7_250", DICT_7X7_250},
      {"DICT_7X7_1000", DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16h5", DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36h10", DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", DICT_APRILTAG_36h11},
  };
  return table;
}

const std::vector<std::pair<std::string, int>>& refinement_table() {
  using namespace cv::aruco;
  static const std::vector<std::pair<std::string, int>> table{
      {"none", CORNER_REFINE_NONE},
      {"subpix", CORNER_REFINE_SUBPIX},
      {"contour", CORNER_REFINE_CONTOUR},
      {"apriltag", CORNER_REFINE_APRILTAG},
  };
  return table;
}

std::vector<std::string> names(const std::vector<std::pair<std::string, int>>& table) {
  std::vector<std::string> v;
  for (const auto& [name, id] : table) v.push_back(name);
  return v;
}

int lookup(const std::vector<std::pair<std::string, int>>& table, const std::string& name,
           const char* what) {
  for (const auto& [n, id] : table)
    if (n == name) return id;
  std::string known;
  for (const auto& [n, id] : table) known += (known.empty() ? "" : ", ") + n;
  throw Error(std::string("unknown ") + what + " '" + name + "' (expected one of " + known + ")");
}

// The square's projected centre: where its diagonals cross (not the corners' mean, which
// perspective pulls toward the near side).
cv::Point2f diagonal_crossing(const std::vector<cv::Point2f>& c) {
  cv::Point2f d1 = c[2] - c[0], d2 = c[3] - c[1], r = c[1] - c[0];
  float den = d1.x * d2.y - d1.y * d2.x;
  if (den == 0) return (c[0] + c[1] + c[2] + c[3]) * 0.25f;
  float s = (r.x * d2.y - r.y * d2.x) / den;
  return c[0] + s * d1;
}

}  // namespace

const std::vector<std::string>& aruco_dictionaries() {
  static const std::vector<std::string> v = names(dictionary_table());
  return v;
}

const std::vector<std::string>& aruco_corner_refinements() {
  static const std::vector<std::string> v = names(refinement_table());
  return v;
}

int aruco_dictionary_id(const std::string& name) {
  return lookup(dictionary_table(), name, "ArUco dictionary");
}

ArucoDetector::ArucoDetector(const ArucoConfig& config)
    : config_(config),
      dictionary_(cv::aruco::getPredefinedDictionary(aruco_dictionary_id(config.dictionary))),
      params_(cv::aruco::DetectorParameters::create()) {
  params_->cornerRefinementMethod =
      lookup(refinement_table(), config.corner_refinement, "ArUco corner refinement");
  if (config.dictionary.rfind("DICT_APRILTAG_", 0) == 0) first_corner_ = 2;
  if (params_->cornerRefinementMethod == cv::aruco::CORNER_REFINE_NONE ||
      params_->cornerRefinementMethod == cv::aruco::CORNER_REFINE_SUBPIX)
    search_.emplace(dictionary_, params_);
}

void ArucoDetector::detect(const cv::Mat& image, Markers& out) {
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw Error("ArUco detection needs an 8-bit gray or BGR image");
  if (image.empty()) throw Error("ArUco detection needs a non-empty image");
  out.clear();
  const cv::Mat* gray = &image;
  if (image.channels() == 3) {  // as detectMarkers turns it grey
    cv::cvtColor(image, gray_, cv::COLOR_BGR2GRAY);
    gray = &gray_;
  }
  if (search_)
    search_->detect(*gray, corners_, ids_);
  else
    cv::aruco::detectMarkers(*gray, dictionary_, corners_, ids_, params_);
  for (std::size_t i = 0; i < ids_.size(); ++i) {
    Marker m;
    m.id = ids_[i];
    m.family = config_.dictionary;
    for (int c = 0; c < 4; ++c) m.corners[c] = corners_[i][(c + first_corner_) % 4];
    m.centre = diagonal_crossing(corners_[i]);
    m.hamming = -1;
    if (!marker_inside_image(m.corners, image.size(), 0.5 / (dictionary_->markerSize + 2))) continue;
    out.push_back(std::move(m));
  }
}

MarkerTemplate ArucoDetector::marker_template(int id) const {
  int modules = dictionary_->markerSize + 2;  // data bits + black border
  cv::Mat marker;
  cv::aruco::drawMarker(dictionary_, id, modules, marker, 1);
  if (first_corner_ == 2) cv::rotate(marker, marker, cv::ROTATE_180);
  MarkerTemplate t;
  cv::copyMakeBorder(marker, t.image, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  t.black_lo = 1;
  t.black_hi = 1 + modules;
  return t;
}

}  // namespace mxr::marker
