// calib.marker_depth: the thesis's marker-fitted depth calibration (4.2.5 eq. 4.2.5,
// 5.2.3, Table 5.3). Over a run it collects pairs (disparity at the marker's centre,
// marker depth Z_M = the marker's translation z) and at the end fits K1, K2 of
//
//   Z = K1 / x + K2,   x = d          disparity in pixels (model "pixels": mxr's disparity port)
//                      x = 255 - d    the thesis's normalised 8-bit map, 255 = zero
//                                     disparity, 0 = unmatched (model "thesis", eq. 4.2.5)
//
// by linear least squares in (1/x, 1). Both are the same law Z = fB / disparity + K2,
// written for two encodings of the disparity.
//
//   inputs:  markers    markers (with pose)
//            disparity  disparity (CV_32FC1): sampled at the marker centre, median of the
//                       valid values in a window x window box
//            reference  scalar, optional: the true depth of the marker (m), e.g. the
//                       measured distance in the thesis's test or a synthetic scene's truth
//   params:  out (JSON file written at close), model, marker_id (-1 = the first marker
//            with a pose), window (odd, px)
//
//   {"id": "fit", "type": "calib.marker_depth", "params": {"out": "depth_fit.json"}}
//
// `out` holds K1, K2, the fit's RMS residual, every pair, and, for the pairs that had a
// reference, Table 5.3: the population standard deviation about the reference
// (sqrt(mean((Z - Z_ref)^2)), mm) and the average error (mean |Z - Z_ref| / Z_ref, %) of
// the marker depth and of the fitted disparity depth (in-sample, as the thesis did),
// beside the thesis's own figures.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr::calib {

enum class DisparityModel { Pixels, Thesis };

struct DepthFit {
  double k1 = 0, k2 = 0;
  double rms = 0;  // m, RMS residual of the fit
  int pairs = 0;
};

// x of the model for a disparity value, or nullopt when d is not a valid disparity
// (NaN, <= 0, or >= 255 under the thesis encoding).
std::optional<double> model_x(double d, DisparityModel model);

// Least squares Z = K1 / x + K2 over the pairs. Throws mxr::Error with fewer than two
// pairs or when every pair has the same disparity.
DepthFit fit_marker_depth(const std::vector<double>& disparity, const std::vector<double>& depth,
                          DisparityModel model);

double depth_from_disparity(double d, const DepthFit& fit, DisparityModel model);

struct DepthError {
  double sigma_mm = 0;           // sqrt(mean((Z - Z_ref)^2)) in mm
  double average_error_pct = 0;  // mean(|Z - Z_ref| / Z_ref) in %
  int n = 0;
};
DepthError depth_error(const std::vector<double>& estimate, const std::vector<double>& reference);

// Median of the valid disparities in the window x window box centred on the pixel
// nearest `at` (clipped to the image), or nullopt when none is valid.
std::optional<double> sample_disparity(const cv::Mat& disparity, cv::Point2f at, int window,
                                       DisparityModel model);

class MarkerDepthNode : public NodeBase<MarkerDepthNode> {
 public:
  static constexpr In<Markers> kMarkers{0, "markers"};
  static constexpr In<cv::Mat> kDisparity{1, "disparity"};
  static constexpr In<double> kReference{2, "reference"};
  static inline const Param<OutputPath> kPath{"path"};
  static inline const Param<DisparityModel> kModel{"model", {{"pixels", DisparityModel::Pixels}, {"thesis", DisparityModel::Thesis}}};
  static inline const Param<int> kMarkerId{"marker_id"}, kWindow{"window"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

 private:
  struct Sample {
    std::int64_t seq;
    double disparity, marker_depth;
    std::optional<double> reference;
  };
  std::string out_;
  DisparityModel model_ = DisparityModel::Pixels;
  int marker_id_ = -1;
  int window_ = 5;
  std::vector<Sample> samples_;
  std::vector<float> scratch_;
};

}  // namespace mxr::calib
