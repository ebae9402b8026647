#include "nodes/eval/disparity_metrics.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "runtime/error.hpp"

namespace mxr {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

DisparityCounts& DisparityCounts::operator+=(const DisparityCounts& o) {
  scored += o.scored;
  estimated += o.estimated;
  for (int k = 0; k < 3; ++k) wrong[k] += o.wrong[k];
  abs_error += o.abs_error;
  return *this;
}

DisparityCounts count_disparity(const cv::Mat& disparity, const cv::Mat& truth, const cv::Mat& mask) {
  if (disparity.type() != CV_32FC1 || truth.type() != CV_32FC1 || disparity.size() != truth.size())
    throw Error("disparity is " + describe(disparity) + ", truth is " + describe(truth) +
                " (want the same size, 32FC1)");
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != truth.size()))
    throw Error("mask is " + describe(mask) + ", truth is " + describe(truth));
  DisparityCounts c;
  for (int y = 0; y < truth.rows; ++y) {
    const float* d = disparity.ptr<float>(y);
    const float* t = truth.ptr<float>(y);
    const std::uint8_t* m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if (!std::isfinite(t[x]) || (m && m[x] == 0)) continue;
      ++c.scored;
      if (!std::isfinite(d[x])) continue;
      ++c.estimated;
      const double e = std::abs(double(d[x]) - t[x]);
      c.abs_error += e;
      for (int k = 0; k < 3; ++k) c.wrong[k] += e > kBadThresholds[k];
    }
  }
  return c;
}

DisparityScores disparity_scores(const DisparityCounts& c) {
  DisparityScores s{};
  for (int k = 0; k < 3; ++k) {
    s.bad[k] = c.scored ? 100.0 * (c.scored - c.estimated + c.wrong[k]) / c.scored : kNaN;
    s.bad_valid[k] = c.estimated ? 100.0 * c.wrong[k] / c.estimated : kNaN;
  }
  s.mae = c.estimated ? c.abs_error / c.estimated : kNaN;
  s.density = c.scored ? 100.0 * c.estimated / c.scored : kNaN;
  return s;
}

void nonoccluded_mask(const cv::Mat& truth_left, const cv::Mat& truth_right, double tolerance,
                      cv::Mat& mask) {
  if (truth_left.type() != CV_32FC1 || truth_right.type() != CV_32FC1 ||
      truth_left.size() != truth_right.size())
    throw Error("truth is " + describe(truth_left) + ", truth_right is " + describe(truth_right) +
                " (want the same size, 32FC1)");
  mask.create(truth_left.size(), CV_8UC1);
  for (int y = 0; y < truth_left.rows; ++y) {
    const float* l = truth_left.ptr<float>(y);
    const float* r = truth_right.ptr<float>(y);
    std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < truth_left.cols; ++x) {
      m[x] = 0;
      if (!std::isfinite(l[x])) continue;
      const int xr = static_cast<int>(std::lround(x - l[x]));
      if (xr < 0 || xr >= truth_left.cols || !std::isfinite(r[xr])) continue;
      m[x] = std::abs(r[xr] - l[x]) <= tolerance ? 255 : 0;
    }
  }
}

json to_json(const DisparityScores& s, const DisparityCounts& c) {
  return {{"bad1", finite_or_null(s.bad[0])},
          {"bad2", finite_or_null(s.bad[1])},
          {"bad4", finite_or_null(s.bad[2])},
          {"bad1_valid", finite_or_null(s.bad_valid[0])},
          {"bad2_valid", finite_or_null(s.bad_valid[1])},
          {"bad4_valid", finite_or_null(s.bad_valid[2])},
          {"mae", finite_or_null(s.mae)},
          {"density", finite_or_null(s.density)},
          {"pixels", c.scored}};
}

NodeSpec DisparityEvaluator::spec() {
  return NodeSpec("eval.disparity",
                  "Scores disparity against ground truth: bad-1/2/4, MAE, density (Middlebury)")
      .input(kDisparity, "disparity", "disparity under test")
      .input(kTruth, "disparity", "ground truth of the same view (NaN = unknown)")
      .optional_input(kMask, "mask", "non-occluded pixels (non-zero)")
      .optional_input(kTruthRight, "disparity", "right-view ground truth, to find occlusions")
      .output(kBad2, "scalar", "this frame's bad-2 over all known pixels, %")
      .param(kPath, "", "JSON summary written at end of stream (\"\" = none)")
      .param(kName, "", "label stored in the summary")
      .param(kPerFrame, false, "store every frame's scores in the summary")
      .param(kOcclusionTolerance, 1.0, "truth_right: left and right truth agree within this")
      .range(0, std::nullopt)
      .unit("px");
}

void DisparityEvaluator::open(const Params& p, OpenContext&) {
  out_ = p.get(kPath);
  name_ = p.get(kName);
  per_frame_ = p.get(kPerFrame);
  occlusion_tolerance_ = p.get(kOcclusionTolerance);
  frames_.clear();
}

void DisparityEvaluator::process(Context& ctx) {
  const cv::Mat& disparity = ctx.in(kDisparity);
  const cv::Mat& truth = ctx.in(kTruth);
  Frame f{ctx.seq(), count_disparity(disparity, truth), {}, false};
  const cv::Mat* mask = ctx.get(kMask);
  if (mask == nullptr) {
    if (const cv::Mat* right = ctx.get(kTruthRight)) {
      nonoccluded_mask(truth, *right, occlusion_tolerance_, mask_);
      mask = &mask_;
    }
  }
  if (mask != nullptr) {
    f.nonocc = count_disparity(disparity, truth, *mask);
    f.has_nonocc = true;
  }
  frames_.push_back(f);
  ctx.emit(kBad2, disparity_scores(f.all).bad[1]);
}

json DisparityEvaluator::summary() const {
  DisparityCounts all, nonocc;
  bool has_nonocc = !frames_.empty();
  json per_frame = json::array();
  for (const Frame& f : frames_) {
    all += f.all;
    nonocc += f.nonocc;
    has_nonocc = has_nonocc && f.has_nonocc;
    if (per_frame_) {
      json j = {{"seq", f.seq}, {"all", to_json(disparity_scores(f.all), f.all)}};
      if (f.has_nonocc) j["nonocc"] = to_json(disparity_scores(f.nonocc), f.nonocc);
      per_frame.push_back(std::move(j));
    }
  }
  json s = {{"name", name_}, {"frames", frames_.size()}, {"all", to_json(disparity_scores(all), all)}};
  if (has_nonocc) s["nonocc"] = to_json(disparity_scores(nonocc), nonocc);
  if (per_frame_) s["per_frame"] = std::move(per_frame);
  return s;
}

void DisparityEvaluator::close(Context&) {
  if (out_.empty()) return;
  const std::filesystem::path parent = std::filesystem::path(out_).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  std::ofstream file(out_);
  file << summary().dump(2) << "\n";
  if (!file) throw Error("cannot write summary file '" + out_ + "'");
}

}  // namespace mxr
