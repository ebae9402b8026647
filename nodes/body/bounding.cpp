#include "nodes/body/bounding.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <string>

namespace mxr {

namespace {

Blob2d make_blob(const std::vector<cv::Point>& contour, double area, BlobShape shape) {
  Blob2d blob;
  blob.bbox = cv::boundingRect(contour);
  blob.area = area;
  // Pixel centres: a box covering columns x .. x + w - 1 is centred at x + (w - 1) / 2.
  const cv::Point2f box_centre(blob.bbox.x + (blob.bbox.width - 1) * 0.5f,
                               blob.bbox.y + (blob.bbox.height - 1) * 0.5f);
  if (shape == BlobShape::Box) {
    blob.ellipse = cv::RotatedRect(box_centre, cv::Size2f(static_cast<float>(blob.bbox.width),
                                                          static_cast<float>(blob.bbox.height)),
                                   0.f);
    blob.centre = box_centre;
  } else {
    blob.ellipse = contour.size() >= 5 ? cv::fitEllipse(contour) : cv::minAreaRect(contour);
    blob.centre = blob.ellipse.center;
  }
  return blob;
}

}  // namespace

void find_blobs(const cv::Mat& mask, const BlobOptions& options, BlobScratch& scratch,
                Blobs2d& blobs) {
  blobs.clear();
  if (mask.type() != CV_8UC1)
    throw Error("bounding shape needs an 8-bit single-channel mask, got type " +
                std::to_string(mask.type()));
  if (mask.empty()) return;
  const cv::Mat* source = &mask;
  if (options.method == BlobMethod::Canny) {
    cv::Canny(mask, scratch.edges, options.canny_low, options.canny_low * options.canny_ratio);
    source = &scratch.edges;
  }
  // findContours reads its input as binary (non-zero = 1) and, since OpenCV 3.2, leaves
  // it untouched.
  cv::findContours(*source, scratch.contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  scratch.by_area.clear();
  for (int i = 0; i < static_cast<int>(scratch.contours.size()); ++i) {
    const double area = cv::contourArea(scratch.contours[i]);
    if (area >= options.min_area) scratch.by_area.emplace_back(area, i);
  }
  const auto count = std::min<std::size_t>(scratch.by_area.size(), options.max_count);
  // Largest first; equal areas keep contour order so results are deterministic.
  std::partial_sort(scratch.by_area.begin(), scratch.by_area.begin() + count,
                    scratch.by_area.end(), [](const auto& a, const auto& b) {
                      return a.first != b.first ? a.first > b.first : a.second < b.second;
                    });
  for (std::size_t k = 0; k < count; ++k)
    blobs.push_back(make_blob(scratch.contours[scratch.by_area[k].second],
                              scratch.by_area[k].first, options.shape));
}

Blobs2d find_blobs(const cv::Mat& mask, const BlobOptions& options) {
  BlobScratch scratch;
  Blobs2d blobs;
  find_blobs(mask, options, scratch, blobs);
  return blobs;
}

template <BlobShape Shape>
NodeSpec BoundingShape<Shape>::spec() {
  const bool box = Shape == BlobShape::Box;
  return NodeSpec(box ? "body.bounding_box" : "body.bounding_ellipse",
                  box ? "BoundingBoxExtractor: mask -> bounding boxes of its largest contours (thesis 4.2.4)"
                      : "BoundingEllipsoidExtractor: mask -> ellipses fitted to its largest contours (thesis 4.2.4)")
      .input(kMask, "mask", "mask from an image extractor")
      .output(kBlobs, "blobs2d", "blobs, largest first")
      .param(kMethod, BlobMethod::Contours, "contours of the mask itself, or of its Canny edges (the thesis)")
      .param(kMaxCount, 1, "most blobs reported (1 = the largest)")
      .range(1, 1000)
      .param(kMinArea, 0.0, "smallest contour area reported")
      .range(0, std::nullopt)
      .unit("px^2")
      .param(kCannyLow, 50.0, "canny: lower hysteresis threshold")
      .range(0, 1000)
      .param(kCannyRatio, 3.0, "canny: upper / lower threshold (Canny recommends 2..3)")
      .range(2, 3);
}

template <BlobShape Shape>
BlobOptions BoundingShape<Shape>::options(const Params& params) {
  BlobOptions o;
  o.shape = Shape;
  o.method = params.get(kMethod);
  o.max_count = params.get(kMaxCount);
  o.min_area = params.get(kMinArea);
  o.canny_low = params.get(kCannyLow);
  o.canny_ratio = params.get(kCannyRatio);
  return o;
}

template <BlobShape Shape>
void BoundingShape<Shape>::open(const Params& params, OpenContext&) {
  options_ = options(params);
}

template <BlobShape Shape>
void BoundingShape<Shape>::process(Context& ctx) {
  Blobs2d blobs;
  blobs.reserve(static_cast<std::size_t>(options_.max_count));
  find_blobs(ctx.in(kMask), options_, scratch_, blobs);
  ctx.emit(kBlobs, std::move(blobs));
}

template class BoundingShape<BlobShape::Box>;
template class BoundingShape<BlobShape::Ellipse>;

}  // namespace mxr
