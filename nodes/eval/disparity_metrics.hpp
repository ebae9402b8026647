// eval.disparity: a disparity map against ground truth, per frame and over the stream,
// as the Middlebury benchmark scores it (Scharstein & Szeliski 2002).
//
//   inputs:  disparity    disparity under test (float px, NaN = none)
//            truth        disparity, ground truth of the same (left) view, NaN = unknown
//            mask         mask, optional: non-zero = non-occluded pixels
//            truth_right  disparity, optional: ground truth of the right view; where no
//                         mask is given, a left pixel is non-occluded when the right
//                         truth at x - d agrees with d within occlusion_tolerance
//   outputs: bad2         scalar: this frame's bad-2 over all known pixels, %
//   params:  out          JSON summary written at end of stream ("" = none)
//            name         label stored in the summary
//            per_frame    also store every frame's scores
//            occlusion_tolerance  px, for truth_right
//
//   {"id": "score", "type": "eval.disparity",
//    "params": {"out": "out/eval/stereo/cones_bm.json", "name": "cones block_match"}}
//
// bad-t: % of the scored pixels (truth known) whose estimate is missing or differs from
// the truth by more than t px; bad-t_valid: the same among pixels with an estimate only;
// mae: mean |d - truth| over pixels with an estimate; density: % of scored pixels with
// an estimate. Scored over all known pixels ("all") and over the non-occluded ones
// ("nonocc") when a mask or truth_right is connected. Pooled over frames.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

inline constexpr double kBadThresholds[3] = {1, 2, 4};

struct DisparityCounts {
  std::int64_t scored = 0;         // pixels with known truth (in the mask)
  std::int64_t estimated = 0;      // of those, pixels with an estimate
  std::int64_t wrong[3] = {0, 0, 0};  // estimated and off by more than 1, 2, 4 px
  double abs_error = 0;            // sum over estimated pixels

  DisparityCounts& operator+=(const DisparityCounts& o);
};

struct DisparityScores {
  double bad[3], bad_valid[3], mae, density;  // %, %, px, %; NaN where 0 / 0
};

// Counts over the pixels where `truth` is a number and `mask` (if not empty) is non-zero.
// Throws mxr::Error when the maps differ in size or are not CV_32FC1 (mask: CV_8UC1).
DisparityCounts count_disparity(const cv::Mat& disparity, const cv::Mat& truth,
                                const cv::Mat& mask = cv::Mat());
DisparityScores disparity_scores(const DisparityCounts& counts);

// 255 where the left pixel (x, y) with truth d is seen by the right camera: the right
// view's truth at (x - d, y) is within `tolerance` of d. 0 elsewhere and where unknown.
void nonoccluded_mask(const cv::Mat& truth_left, const cv::Mat& truth_right, double tolerance,
                      cv::Mat& mask);

json to_json(const DisparityScores& s, const DisparityCounts& c);

class DisparityEvaluator : public NodeBase<DisparityEvaluator> {
 public:
  static constexpr In<cv::Mat> kDisparity{0, "disparity"};
  static constexpr In<cv::Mat> kTruth{1, "truth"};
  static constexpr In<cv::Mat> kMask{2, "mask"};
  static constexpr In<cv::Mat> kTruthRight{3, "truth_right"};
  static constexpr Out<double> kBad2{0, "bad2"};
  static inline const Param<OutputPath> kPath{"path"};
  static inline const Param<std::string> kName{"name"};
  static inline const Param<bool> kPerFrame{"per_frame"};
  static inline const Param<double> kOcclusionTolerance{"occlusion_tolerance"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

  json summary() const;

 private:
  struct Frame {
    std::int64_t seq;
    DisparityCounts all, nonocc;
    bool has_nonocc;
  };
  std::string out_, name_;
  bool per_frame_ = false;
  double occlusion_tolerance_ = 1;
  cv::Mat mask_;
  std::vector<Frame> frames_;
};

}  // namespace mxr
