#include "nodes/calib/marker_depth.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

namespace mxr::calib {

std::optional<double> model_x(double d, DisparityModel model) {
  if (!std::isfinite(d) || d <= 0) return std::nullopt;
  if (model == DisparityModel::Pixels) return d;
  if (d >= 255) return std::nullopt;  // 255 is zero disparity: infinitely far
  return 255 - d;
}

DepthFit fit_marker_depth(const std::vector<double>& disparity, const std::vector<double>& depth,
                          DisparityModel model) {
  if (disparity.size() != depth.size())
    throw Error("fit_marker_depth: " + std::to_string(disparity.size()) + " disparities but " +
                std::to_string(depth.size()) + " depths");
  // Normal equations of Z = K1 u + K2, u = 1 / x.
  double su = 0, suu = 0, sz = 0, suz = 0;
  int n = 0;
  std::vector<double> u;
  for (std::size_t i = 0; i < disparity.size(); ++i) {
    std::optional<double> x = model_x(disparity[i], model);
    if (!x) throw Error("fit_marker_depth: disparity " + std::to_string(disparity[i]) + " is not valid");
    double ui = 1 / *x;
    u.push_back(ui);
    su += ui, suu += ui * ui, sz += depth[i], suz += ui * depth[i];
    ++n;
  }
  if (n < 2) throw Error("the marker depth fit needs at least 2 (disparity, marker depth) pairs, got " + std::to_string(n));
  double det = n * suu - su * su;
  if (!(std::abs(det) > 1e-12 * n * suu))
    throw Error("the marker depth fit needs pairs at different disparities (all " + std::to_string(n) +
                " pairs have the same)");
  DepthFit fit;
  fit.k1 = (n * suz - su * sz) / det;
  fit.k2 = (sz - fit.k1 * su) / n;
  fit.pairs = n;
  double ss = 0;
  for (int i = 0; i < n; ++i) {
    double r = depth[i] - (fit.k1 * u[i] + fit.k2);
    ss += r * r;
  }
  fit.rms = std::sqrt(ss / n);
  return fit;
}

double depth_from_disparity(double d, const DepthFit& fit, DisparityModel model) {
  std::optional<double> x = model_x(d, model);
  return x ? fit.k1 / *x + fit.k2 : std::nan("");
}

DepthError depth_error(const std::vector<double>& estimate, const std::vector<double>& reference) {
  DepthError e;
  double ss = 0, pct = 0;
  for (std::size_t i = 0; i < estimate.size() && i < reference.size(); ++i) {
    double d = estimate[i] - reference[i];
    ss += d * d;
    pct += std::abs(d) / reference[i];
    ++e.n;
  }
  if (e.n == 0) return e;
  e.sigma_mm = std::sqrt(ss / e.n) * 1000;
  e.average_error_pct = pct / e.n * 100;
  return e;
}

namespace {

std::optional<double> median_valid(const cv::Mat& disparity, cv::Point2f at, int window,
                                   DisparityModel model, std::vector<float>& values) {
  int cx = cvRound(at.x), cy = cvRound(at.y), h = window / 2;
  values.clear();
  for (int y = std::max(0, cy - h); y <= std::min(disparity.rows - 1, cy + h); ++y) {
    const float* row = disparity.ptr<float>(y);
    for (int x = std::max(0, cx - h); x <= std::min(disparity.cols - 1, cx + h); ++x)
      if (model_x(row[x], model)) values.push_back(row[x]);
  }
  if (values.empty()) return std::nullopt;
  auto mid = values.begin() + values.size() / 2;
  std::nth_element(values.begin(), mid, values.end());
  if (values.size() % 2 == 1) return *mid;
  float upper = *mid;
  float lower = *std::max_element(values.begin(), mid);
  return (double(lower) + upper) / 2;
}

json error_json(const DepthError& e) {
  return {{"sigma_mm", e.sigma_mm}, {"average_error_pct", e.average_error_pct}, {"pairs", e.n}};
}

}  // namespace

std::optional<double> sample_disparity(const cv::Mat& disparity, cv::Point2f at, int window,
                                       DisparityModel model) {
  std::vector<float> values;
  return median_valid(disparity, at, window, model, values);
}

NodeSpec MarkerDepthNode::spec() {
  NodeSpec s("calib.marker_depth", "Fits Z = K1 / d + K2 (thesis eq. 4.2.5) from marker depth and disparity");
  s.input(kMarkers, "markers", "markers with pose; Z_M = translation z")
      .input(kDisparity, "disparity", "disparity image (CV_32FC1) sampled at the marker centre")
      .optional_input(kReference, "scalar", "true depth of the marker (m), for Table 5.3")
      .required(kPath, "JSON file written at the end: K1, K2, pairs, Table 5.3")
      .check([](const json& v) { return v.get<std::string>().empty() ? "must name a file" : ""; })
      .param(kModel, DisparityModel::Pixels,
             "disparity encoding: pixels (Z = K1/d + K2) or thesis (8-bit, Z = K1/(255 - d) + K2)")
      .param(kMarkerId, -1, "marker to use (-1 = the first with a pose)")
      .range(-1, std::nullopt)
      .param(kWindow, 5, "side of the box the disparity median is taken over")
      .range(1, 101)
      .unit("px")
      .check([](const json& v) {
        return v.get<int>() % 2 == 1 ? std::string() : "must be odd (got " + v.dump() + ")";
      });
  return s;
}

void MarkerDepthNode::open(const Params& params, OpenContext& ctx) {
  (void)ctx;
  out_ = params.get(kPath);
  model_ = params.get(kModel);
  marker_id_ = params.get(kMarkerId);
  window_ = params.get(kWindow);
  scratch_.reserve(static_cast<std::size_t>(window_ * window_));
  samples_.clear();
}

void MarkerDepthNode::process(Context& ctx) {
  const Markers& markers = ctx.in(kMarkers);
  const cv::Mat& disparity = ctx.in(kDisparity);
  if (disparity.type() != CV_32FC1)
    throw Error("disparity must be CV_32FC1 (got type " + std::to_string(disparity.type()) + ")");
  const Marker* marker = nullptr;
  for (const Marker& m : markers)
    if (m.has_pose && (marker_id_ < 0 || m.id == marker_id_)) {
      marker = &m;
      break;
    }
  if (!marker) return;
  std::optional<double> d = median_valid(disparity, marker->centre, window_, model_, scratch_);
  if (!d) return;
  std::optional<double> reference;
  if (const double* r = ctx.get(kReference)) reference = *r;
  samples_.push_back({ctx.seq(), *d, marker->translation[2], reference});
}

void MarkerDepthNode::close(Context& ctx) {
  (void)ctx;
  std::vector<double> d, z;
  for (const Sample& s : samples_) d.push_back(s.disparity), z.push_back(s.marker_depth);
  DepthFit fit = fit_marker_depth(d, z, model_);

  json samples = json::array();
  std::vector<double> ref, marker_z, disparity_z;
  for (const Sample& s : samples_) {
    double zd = depth_from_disparity(s.disparity, fit, model_);
    json j = {{"seq", s.seq}, {"disparity", s.disparity}, {"marker_depth", s.marker_depth}, {"disparity_depth", zd}};
    if (s.reference) {
      j["reference"] = *s.reference;
      ref.push_back(*s.reference);
      marker_z.push_back(s.marker_depth);
      disparity_z.push_back(zd);
    }
    samples.push_back(std::move(j));
  }
  json report = {
      {"model", model_ == DisparityModel::Pixels ? "Z = K1 / d + K2" : "Z = K1 / (255 - d) + K2"},
      {"K1", fit.k1},
      {"K2", fit.k2},
      {"fit_rms_m", fit.rms},
      {"pairs", fit.pairs},
  };
  if (!ref.empty())
    report["table_5_3"] = {
        {"marker_tracker", error_json(depth_error(marker_z, ref))},
        {"disparity_map", error_json(depth_error(disparity_z, ref))},
        {"thesis", {{"marker_tracker", {{"sigma_mm", 7.718}, {"average_error_pct", 0.583}}},
                    {"disparity_map", {{"sigma_mm", 18.627}, {"average_error_pct", 1.847}}}}},
    };
  report["samples"] = std::move(samples);

  std::ofstream f(out_);
  if (!f) throw Error("cannot write '" + out_ + "'");
  f << report.dump(2) << "\n";
  if (!f) throw Error("writing '" + out_ + "' failed");
}

}  // namespace mxr::calib
