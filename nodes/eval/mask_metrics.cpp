#include "nodes/eval/mask_metrics.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "nodes/io/image_files.hpp"
#include "nodes/types.hpp"

namespace mxr {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ratio(std::int64_t a, std::int64_t b) {
  return b == 0 ? kNaN : static_cast<double>(a) / static_cast<double>(b);
}

json scores_json(const MaskScores& s) {
  return {{"v_c", finite_or_null(s.v_c)},
          {"v_i", finite_or_null(s.v_i)},
          {"precision", finite_or_null(s.precision)},
          {"recall", finite_or_null(s.recall)},
          {"f1", finite_or_null(s.f1)}};
}

}  // namespace

MaskCounts& MaskCounts::operator+=(const MaskCounts& o) {
  tp += o.tp;
  fp += o.fp;
  fn += o.fn;
  tn += o.tn;
  shadow += o.shadow;
  shadow_fp += o.shadow_fp;
  return *this;
}

MaskCounts count_mask(const cv::Mat& mask, const cv::Mat& truth, TruthEncoding encoding,
                      const cv::Mat& roi) {
  if (mask.type() != CV_8UC1) throw Error("mask must be CV_8UC1, got " + describe(mask));
  if (truth.type() != CV_8UC1 || truth.size() != mask.size())
    throw Error("truth is " + describe(truth) + ", mask is " + describe(mask) +
                " (want the same size, CV_8UC1)");
  if (!roi.empty() && (roi.type() != CV_8UC1 || roi.size() != mask.size()))
    throw Error("roi is " + describe(roi) + ", mask is " + describe(mask));
  MaskCounts c;
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    const std::uint8_t* t = truth.ptr<std::uint8_t>(y);
    const std::uint8_t* r = roi.empty() ? nullptr : roi.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (r != nullptr && r[x] == 0) continue;
      bool positive;
      if (encoding == TruthEncoding::Binary) {
        positive = t[x] > 127;
      } else {
        if (t[x] != 0 && t[x] != 50 && t[x] != 255) continue;  // 85 outside ROI, 170 unknown
        positive = t[x] == 255;
        if (t[x] == 50) {
          ++c.shadow;
          c.shadow_fp += m[x] != 0;
        }
      }
      const bool predicted = m[x] != 0;
      c.tp += positive && predicted;
      c.fn += positive && !predicted;
      c.fp += !positive && predicted;
      c.tn += !positive && !predicted;
    }
  }
  return c;
}

MaskScores mask_scores(const MaskCounts& c) {
  MaskScores s;
  s.v_c = ratio(c.tp, c.truth_positive());
  s.v_i = ratio(c.fp, c.truth_positive());
  s.recall = s.v_c;
  s.precision = ratio(c.tp, c.tp + c.fp);
  s.f1 = ratio(2 * c.tp, 2 * c.tp + c.fp + c.fn);  // = 2PR / (P + R)
  return s;
}

void truth_foreground(const cv::Mat& truth, TruthEncoding encoding, cv::Mat& out) {
  if (encoding == TruthEncoding::Binary)
    cv::threshold(truth, out, 127, 255, cv::THRESH_BINARY);
  else
    cv::compare(truth, 255, out, cv::CMP_EQ);
}

bool bbox_matches(const cv::Rect& box, const cv::Mat& truth_fg, double tolerance) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(truth_fg, labels, stats, centroids, 8, CV_32S);
  const cv::Point2d c(box.x + (box.width - 1) * 0.5, box.y + (box.height - 1) * 0.5);
  for (int i = 1; i < n; ++i) {
    const cv::Rect o(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                     stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    const bool centred = c.x >= o.x && c.x <= o.x + o.width - 1 && c.y >= o.y &&
                         c.y <= o.y + o.height - 1;
    const double alpha_w = std::abs(box.width - o.width) / static_cast<double>(o.width);
    const double alpha_h = std::abs(box.height - o.height) / static_cast<double>(o.height);
    if (centred && alpha_w < tolerance && alpha_h < tolerance) return true;
  }
  return false;
}

NodeSpec MaskEvaluator::spec() {
  return NodeSpec("eval.mask",
                  "Scores a mask against ground truth: V_C, V_I (thesis 5.2.2), precision, recall, F1")
      .input(kMask, "mask", "mask under test")
      .input(kTruth, "image.gray8", "ground-truth labels")
      .optional_input(kBlobs, "blobs2d", "blobs found in the mask, for the bbox success rate")
      .output(kVc, "scalar", "this frame's V_C (NaN when the truth has no foreground)")
      .output(kVi, "scalar", "this frame's V_I (NaN when the truth has no foreground)")
      .param(kTruthEncoding, TruthEncoding::Binary,
             "binary: > 127 is foreground; cdnet: 255 fg, 0/50 bg (50 shadow), 85/170 unscored")
      .param(kRoi, "", "mask file of the scored region (\"\" = everything)")
      .param(kPath, "", "JSON summary written at end of stream (\"\" = none)")
      .param(kName, "", "label stored in the summary")
      .param(kPerFrame, false, "store every frame's counts in the summary");
}

void MaskEvaluator::open(const Params& params, OpenContext&) {
  encoding_ = params.get(kTruthEncoding);
  out_ = params.get(kPath);
  name_ = params.get(kName);
  per_frame_ = params.get(kPerFrame);
  frames_.clear();
  roi_.release();
  if (const std::string roi = params.get(kRoi); !roi.empty()) {
    roi_ = read_image(roi, PixelFormat::Gray8);
  }
  if (!out_.empty()) {
    // Fail now, not after the whole stream has run.
    const std::filesystem::path dir = std::filesystem::path(out_).parent_path();
    std::error_code ec;
    if (!dir.empty()) std::filesystem::create_directories(dir, ec);
    std::ofstream probe(out_);
    if (!probe) throw Error("cannot write summary file '" + out_ + "'");
  }
}

void MaskEvaluator::process(Context& ctx) {
  const cv::Mat& mask = ctx.in(kMask);
  const cv::Mat& truth = ctx.in(kTruth);
  Frame f{ctx.seq(), count_mask(mask, truth, encoding_, roi_), -1};
  if (const Blobs2d* blobs = ctx.get(kBlobs); blobs != nullptr && f.counts.truth_positive() > 0) {
    truth_foreground(truth, encoding_, truth_fg_);
    if (!roi_.empty()) cv::bitwise_and(truth_fg_, roi_, truth_fg_);
    f.bbox = !blobs->empty() && bbox_matches(blobs->front().bbox, truth_fg_) ? 1 : 0;
  }
  const MaskScores s = mask_scores(f.counts);
  frames_.push_back(f);
  ctx.emit(kVc, s.v_c);
  ctx.emit(kVi, s.v_i);
}

json MaskEvaluator::summary() const {
  MaskCounts total;
  double sums[5] = {0, 0, 0, 0, 0};
  int counted[5] = {0, 0, 0, 0, 0};
  int with_truth = 0, bbox_frames = 0, bbox_success = 0;
  json per_frame = json::array();
  for (const Frame& f : frames_) {
    total += f.counts;
    if (f.bbox >= 0) {
      ++bbox_frames;
      bbox_success += f.bbox;
    }
    const MaskScores s = mask_scores(f.counts);
    if (per_frame_)
      per_frame.push_back({{"seq", f.seq},
                           {"tp", f.counts.tp},
                           {"fp", f.counts.fp},
                           {"fn", f.counts.fn},
                           {"v_c", finite_or_null(s.v_c)},
                           {"v_i", finite_or_null(s.v_i)},
                           {"bbox", f.bbox}});
    if (f.counts.truth_positive() == 0) continue;
    ++with_truth;
    const double v[5] = {s.v_c, s.v_i, s.precision, s.recall, s.f1};
    for (int k = 0; k < 5; ++k)
      if (std::isfinite(v[k])) {
        sums[k] += v[k];
        ++counted[k];
      }
  }
  auto mean_of = [&](int k) { return counted[k] ? sums[k] / counted[k] : kNaN; };
  const MaskScores mean{mean_of(0), mean_of(1), mean_of(2), mean_of(3), mean_of(4)};
  json pooled = scores_json(mask_scores(total));
  pooled["tp"] = total.tp;
  pooled["fp"] = total.fp;
  pooled["fn"] = total.fn;
  pooled["tn"] = total.tn;
  json j = {{"name", name_},
            {"frames", frames_.size()},
            {"frames_with_truth", with_truth},
            {"pooled", pooled},
            {"mean_per_frame", scores_json(mean)},
            {"bbox", {{"frames", bbox_frames},
                      {"success", bbox_success},
                      {"rate", finite_or_null(ratio(bbox_success, bbox_frames))}}}};
  if (encoding_ == TruthEncoding::Cdnet)
    j["shadow"] = {{"pixels", total.shadow},
                   {"as_foreground", total.shadow_fp},
                   {"error_rate", finite_or_null(ratio(total.shadow_fp, total.shadow))}};
  if (per_frame_) j["per_frame"] = per_frame;
  return j;
}

void MaskEvaluator::close(Context&) {
  if (out_.empty()) return;
  std::ofstream file(out_);
  file << summary().dump(2) << "\n";
  if (!file) throw Error("cannot write summary file '" + out_ + "'");
}

}  // namespace mxr
