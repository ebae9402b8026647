#include "nodes/marker/apriltag_detector.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include "nodes/marker/border.hpp"
#include "runtime/error.hpp"

namespace mxr::marker {

namespace {

struct FamilyMaker {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const FamilyMaker kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
};

const FamilyMaker& find_family(const std::string& name) {
  for (const FamilyMaker& f : kFamilies)
    if (name == f.name) return f;
  std::string known;
  for (const FamilyMaker& f : kFamilies) known += std::string(known.empty() ? "" : ", ") + f.name;
  throw Error("unknown AprilTag family '" + name + "' (expected one of " + known + ")");
}

// The library's corners run counter-clockwise from the tag's bottom-left; marker order is
// clockwise from its top-left.
constexpr int kLibraryCorner[4] = {3, 2, 1, 0};

}  // namespace

const std::vector<std::string>& apriltag_families() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const FamilyMaker& f : kFamilies) v.push_back(f.name);
    return v;
  }();
  return names;
}

AprilTagDetector::AprilTagDetector(const AprilTagConfig& config) : config_(config) {
  const FamilyMaker& maker = find_family(config.family);
  if (config.decimate < 1) throw Error("decimate must be >= 1 (got " + std::to_string(config.decimate) + ")");
  if (config.threads < 1) throw Error("threads must be >= 1 (got " + std::to_string(config.threads) + ")");
  if (config.max_hamming < 0 || config.max_hamming > 3)
    throw Error("max_hamming must be 0..3 (got " + std::to_string(config.max_hamming) + ")");
  family_ = maker.create();
  destroy_family_ = maker.destroy;
  // Half the border: enough white for the edge fit, without losing close-up tags whose
  // black square is whole.
  ring_ = (family_->total_width - family_->width_at_border) / 4.0 / family_->width_at_border;
  detector_ = apriltag_detector_create();
  apriltag_detector_add_family_bits(detector_, family_, config.max_hamming);
  detector_->quad_decimate = static_cast<float>(config.decimate);
  detector_->quad_sigma = static_cast<float>(config.sigma);
  detector_->nthreads = config.threads;
  detector_->refine_edges = config.refine_edges;
  detector_->decode_sharpening = config.sharpening;
}

AprilTagDetector::~AprilTagDetector() {
  if (detector_) apriltag_detector_destroy(detector_);
  if (family_) destroy_family_(family_);
}

cv::Size quad_search_size(cv::Size image, double decimate) {
  // image_u8_decimate's arithmetic, on the float the detector keeps.
  const auto factor = static_cast<float>(decimate);
  if (factor == 1.5f) return {image.width / 3 * 2, image.height / 3 * 2};
  if (factor <= 1) return image;
  const int step = static_cast<int>(factor);
  return {1 + (image.width - 1) / step, 1 + (image.height - 1) / step};
}

void AprilTagDetector::detect(const cv::Mat& gray, Markers& out) {
  if (gray.type() != CV_8UC1) throw Error("AprilTag detection needs an 8-bit gray image");
  if (gray.empty()) throw Error("AprilTag detection needs a non-empty image");
  out.clear();
  // libapriltag 3.3 reads past its buffers when the image it searches for quads has fewer
  // than 3 rows or no column (a 640 x 4 frame at decimate 2 crashes it); no tag fits there.
  const cv::Size searched = quad_search_size(gray.size(), config_.decimate);
  if (searched.height < 3 || searched.width < 1) return;
  // The library only reads the image; image_u8_t has no const form.
  image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step[0]),
                const_cast<uint8_t*>(gray.ptr<uint8_t>())};
  zarray_t* detections = apriltag_detector_detect(detector_, &im);
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det;
    zarray_get(detections, i, &det);
    if (det->decision_margin < config_.min_margin) continue;
    Marker m;
    m.id = det->id;
    m.family = config_.family;
    for (int c = 0; c < 4; ++c) {
      const double* p = det->p[kLibraryCorner[c]];
      m.corners[c] = cv::Point2f(static_cast<float>(p[0] - 0.5), static_cast<float>(p[1] - 0.5));
    }
    m.centre = cv::Point2f(static_cast<float>(det->c[0] - 0.5), static_cast<float>(det->c[1] - 0.5));
    m.hamming = det->hamming;
    m.decision_margin = det->decision_margin;
    if (!marker_inside_image(m.corners, gray.size(), ring_)) continue;
    out.push_back(std::move(m));
  }
  apriltag_detections_destroy(detections);
}

cv::Mat apriltag_image(const std::string& family, int id, double* black_lo, double* black_hi) {
  const FamilyMaker& maker = find_family(family);
  apriltag_family_t* tf = maker.create();
  if (id < 0 || id >= static_cast<int>(tf->ncodes)) {
    int n = static_cast<int>(tf->ncodes);
    maker.destroy(tf);
    throw Error(family + " has ids 0.." + std::to_string(n - 1) + " (got " + std::to_string(id) + ")");
  }
  image_u8_t* im = apriltag_to_image(tf, id);
  cv::Mat out = cv::Mat(im->height, im->width, CV_8UC1, im->buf, im->stride).clone();
  double lo = (tf->total_width - tf->width_at_border) / 2.0;
  if (black_lo) *black_lo = lo;
  if (black_hi) *black_hi = lo + tf->width_at_border;
  image_u8_destroy(im);
  maker.destroy(tf);
  return out;
}

}  // namespace mxr::marker
