// eval.mask: a mask against its ground truth, per frame and over the whole stream
// (thesis 5.2.2: V_C = T_C / T_GT, V_I = T_I / T_GT, and the bounding-box success rate
// alpha_w, alpha_h < 0.25; plus precision, recall, F1 as CDnet scores them).
//
//   inputs:  mask    mask under test
//            truth   image.gray8 ground truth, same seq
//            blobs   blobs2d, optional: each frame's best blob against the truth objects
//   outputs: v_c, v_i  scalar per frame (NaN when the truth has no foreground)
//   params:  truth_encoding  binary (> 127 = foreground) or cdnet (255 foreground,
//                    0 and 50 background, 50 = shadow, 85 and 170 not scored)
//            roi     mask file: only its non-zero pixels are scored ("" = all)
//            out     JSON summary written at end of stream ("" = none)
//            name    label stored in the summary
//            per_frame  also store every frame's counts in the summary
//
//   {"id": "score", "type": "eval.mask",
//    "params": {"truth_encoding": "cdnet", "out": "out/bgsub/fe1.json", "name": "fe1"}}
//
// Summary: pooled counts and scores over all scored pixels, the mean of the per-frame
// V_C / V_I / precision / recall / F1 over frames whose truth has foreground (the thesis
// averages per frame), the shadow error rate (cdnet: GT-50 pixels called foreground) and
// the bounding-box success rate. A blob matches a truth object (a connected component of
// foreground) when its bbox centre lies in the object's bbox and |w_B - w_O| / w_O < 0.25
// and |h_B - h_O| / h_O < 0.25.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

enum class TruthEncoding { Binary, Cdnet };

struct MaskCounts {
  std::int64_t tp = 0, fp = 0, fn = 0, tn = 0;
  std::int64_t shadow = 0, shadow_fp = 0;  // cdnet: shadow pixels, and those called foreground

  std::int64_t truth_positive() const { return tp + fn; }  // T_GT
  MaskCounts& operator+=(const MaskCounts& o);
};

struct MaskScores {
  double v_c, v_i, precision, recall, f1;  // NaN where undefined (0 / 0)
};

// Counts over the pixels the truth scores (and `roi`, if not empty, marks non-zero).
MaskCounts count_mask(const cv::Mat& mask, const cv::Mat& truth, TruthEncoding encoding,
                      const cv::Mat& roi = cv::Mat());
MaskScores mask_scores(const MaskCounts& counts);

// 255 where the truth is foreground.
void truth_foreground(const cv::Mat& truth, TruthEncoding encoding, cv::Mat& out);
// Thesis 5.2.2: does `box` match one of the foreground objects of `truth_fg`?
bool bbox_matches(const cv::Rect& box, const cv::Mat& truth_fg, double tolerance = 0.25);

class MaskEvaluator : public NodeBase<MaskEvaluator> {
 public:
  static constexpr In<cv::Mat> kMask{0, "mask"};
  static constexpr In<cv::Mat> kTruth{1, "truth"};
  static constexpr In<Blobs2d> kBlobs{2, "blobs"};
  static constexpr Out<double> kVc{0, "v_c"};
  static constexpr Out<double> kVi{1, "v_i"};
  static inline const Param<TruthEncoding> kTruthEncoding{
      "truth_encoding", {{"binary", TruthEncoding::Binary}, {"cdnet", TruthEncoding::Cdnet}}};
  static inline const Param<InputPath> kRoi{"roi"};
  static inline const Param<OutputPath> kPath{"path"};
  static inline const Param<std::string> kName{"name"};
  static inline const Param<bool> kPerFrame{"per_frame"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

  json summary() const;

 private:
  struct Frame {
    std::int64_t seq;
    MaskCounts counts;
    int bbox = -1;  // -1 not judged, 0 failed, 1 matched
  };

  TruthEncoding encoding_ = TruthEncoding::Binary;
  cv::Mat roi_, truth_fg_;
  std::string out_, name_;
  bool per_frame_ = false;
  std::vector<Frame> frames_;
};

}  // namespace mxr
