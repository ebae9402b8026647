// AprilTag 3 detection (Olson 2011; Wang & Olson 2016; Krogius et al. 2019) through the
// Debian libapriltag, with its results in mxr's conventions:
// - corners in marker order (top-left, top-right, bottom-right, bottom-left of the tag's
//   black square as the tag is drawn; clockwise in an upright view), which is OpenCV
//   ArUco's order; the library's own order is the reverse (counter-clockwise from the
//   bottom-left);
// - OpenCV pixel convention: the library puts (0, 0) at the top-left corner of the
//   top-left pixel, so 0.5 px is subtracted from its corners and centre.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/types.hpp"

struct apriltag_detector;
struct apriltag_family;

namespace mxr::marker {

struct AprilTagConfig {
  std::string family = "tag36h11";
  // Defaults are libapriltag's own (decimate 2, refine_edges on): a quarter of the pixels
  // for quad finding, corners snapped back to full-resolution edges. Its regression
  // references (test_detection.c) use decimate 1 without refine_edges: decimate 2 misses
  // some small tags (3 of 12 of 28-31 px and 7 of 25 of 13-18 px in the shared photos), and
  // refine_edges moves corners up to 0.8 px off those references (towards the truth on
  // synthetic tags: ~0.4 -> ~0.15 px for small tags).
  double decimate = 2.0;      // quad_decimate: quads are found on an image this much smaller
  double sigma = 0.0;         // quad_sigma: Gaussian blur (px) before quad finding
  int threads = 1;
  bool refine_edges = true;   // snap quad edges to strong gradients (full resolution)
  double sharpening = 0.25;   // decode_sharpening
  double min_margin = 0.0;    // drop detections with a lower decision margin
  int max_hamming = 2;        // bits corrected when decoding (0..3)
};

// The families libapriltag 3.3 ships, by their library names.
const std::vector<std::string>& apriltag_families();

// The size of the image libapriltag searches for quads: `image` after quad_decimate.
cv::Size quad_search_size(cv::Size image, double decimate);

class AprilTagDetector {
 public:
  // Throws mxr::Error on an unknown family or a value out of range.
  explicit AprilTagDetector(const AprilTagConfig& config);
  ~AprilTagDetector();
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;

  // `gray` is CV_8UC1 and not empty. Replaces the contents of `out`; order as the library
  // reports. Tags not inside the image with half their white border are dropped
  // (border.hpp). An image too small to search (quad_search_size) has no tags.
  void detect(const cv::Mat& gray, Markers& out);

  const AprilTagConfig& config() const { return config_; }

 private:
  AprilTagConfig config_;
  apriltag_family* family_ = nullptr;
  void (*destroy_family_)(apriltag_family*) = nullptr;
  double ring_ = 0;  // the tag's border beyond its black square, fraction of its edge
  apriltag_detector* detector_ = nullptr;
};

// The tag's own image from its family's bit code: total_width x total_width px, CV_8UC1,
// white border included (one module per pixel). `black_lo` / `black_hi` receive where the
// black square's outer edge lies, in pixel-edge units (0 = the image's left edge).
cv::Mat apriltag_image(const std::string& family, int id, double* black_lo = nullptr,
                       double* black_hi = nullptr);

}  // namespace mxr::marker
