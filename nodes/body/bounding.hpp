// body.bounding_box and body.bounding_ellipse: BoundingBoxExtractor and
// BoundingEllipsoidExtractor (thesis 4.2.4.1).
//
//   inputs:  mask    mask from an image extractor
//   outputs: blobs   blobs2d, largest first: bbox, ellipse, centre, area (contour area)
//   params:  method      contours (outer contours of the mask) or canny (the thesis way:
//                        Canny edges, hysteresis canny_low : canny_low * canny_ratio with
//                        a ratio of 2..3, then contours of the edges)
//            max_count   at most this many blobs (1 = the largest only, the thesis default)
//            min_area    contours smaller than this (px^2) are left out
//
//   {"id": "hand", "type": "body.bounding_box", "params": {"max_count": 1, "min_area": 50}}
//
// bounding_box: the ellipse is the one inscribed in the bbox and the centre is the bbox
// centre (the thesis derives both from the box). bounding_ellipse: the ellipse is fitted
// to the contour (cv::fitEllipse; contours of < 5 points fall back to the min-area
// rectangle) and the centre is the ellipse's.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

enum class BlobShape { Box, Ellipse };
enum class BlobMethod { Contours, Canny };

struct BlobOptions {
  BlobShape shape = BlobShape::Box;
  BlobMethod method = BlobMethod::Contours;
  int max_count = 1;
  double min_area = 0;
  double canny_low = 50, canny_ratio = 3;
};

// Scratch space kept between calls so steady-state calls reuse their buffers.
struct BlobScratch {
  std::vector<std::vector<cv::Point>> contours;
  std::vector<std::pair<double, int>> by_area;
  cv::Mat edges;
};

// The blobs of a CV_8UC1 mask (non-zero = object), largest contour area first.
void find_blobs(const cv::Mat& mask, const BlobOptions& options, BlobScratch& scratch,
                Blobs2d& blobs);
Blobs2d find_blobs(const cv::Mat& mask, const BlobOptions& options);

template <BlobShape Shape>
class BoundingShape : public NodeBase<BoundingShape<Shape>> {
 public:
  template <class T>
  using Param = ParamHandle<BoundingShape<Shape>, T>;
  static constexpr In<cv::Mat> kMask{0, "mask"};
  static constexpr Out<Blobs2d> kBlobs{0, "blobs"};
  static inline const Param<BlobMethod> kMethod{"method", {{"contours", BlobMethod::Contours}, {"canny", BlobMethod::Canny}}};
  static inline const Param<int> kMaxCount{"max_count"};
  static inline const Param<double> kMinArea{"min_area"}, kCannyLow{"canny_low"}, kCannyRatio{"canny_ratio"};
  static NodeSpec spec();
  // The blobs' options as a node's validated params give them.
  static BlobOptions options(const Params& params);

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  BlobOptions options_;
  BlobScratch scratch_;
};

using BoundingBox = BoundingShape<BlobShape::Box>;
using BoundingEllipse = BoundingShape<BlobShape::Ellipse>;

}  // namespace mxr
