// extract.foreground: ForegroundExtractor1 and 2 (thesis 4.2.1, eqs. 4.2.1, 4.2.2), and
// OpenCV's MOG2 for comparison.
//
//   inputs:  image       image.bgr8
//            background  image.bgr8, optional, newest packet used (a static background
//                        from a source that fires once, or a slowly changing one)
//   outputs: mask        mask, 255 = foreground
//            background  image.bgr8, the background model used for this frame (for
//                        extract.shadow); not emitted while it is still being learned
//   params:  method      per_channel (ForegroundExtractor1: |I - B| > threshold per
//                        channel; space gray or bgr, in bgr `combine` any or all channels),
//                        euclidean (ForegroundExtractor2: sqrt(dB^2 + dG^2 + dR^2) > threshold),
//                        mog2 (cv::BackgroundSubtractorMOG2: history, var_threshold,
//                        detect_shadows; shadow pixels count as background)
//            background  file to read the background from ("" = none)
//            learn_frames  frames learned into the background before extracting (their
//                        masks are empty; mog2 learns all along instead)
//            learn       mean or median of those frames: the median ignores objects that
//                        pass through (busy scenes), at the cost of keeping the frames
//            learn_rate  running-average update B <- (1 - a) B + a I at background pixels
//
//   {"id": "fg", "type": "extract.foreground",
//    "params": {"method": "per_channel", "space": "bgr", "combine": "all", "threshold": 30,
//               "learn_frames": 120, "learn": "median"}}
//
// The background comes from the port when a packet is there, else the file, else learning.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/video/background_segm.hpp>
#include <vector>

#include "nodes/mat_pool.hpp"
#include "runtime/node.hpp"

namespace mxr {

enum class ChannelCombine { Any, All };

// ForegroundExtractor1 on grey images: 255 where |I - B| > threshold. CV_8UC1 inputs.
void foreground_gray(const cv::Mat& image, const cv::Mat& background, int threshold,
                     cv::Mat& mask);
// ForegroundExtractor1 on BGR images: 255 where any / all channels differ by > threshold.
void foreground_bgr(const cv::Mat& image, const cv::Mat& background, int threshold,
                    ChannelCombine combine, cv::Mat& mask);
// ForegroundExtractor2: 255 where the BGR distance exceeds threshold. CV_8UC3 inputs.
void foreground_euclidean(const cv::Mat& image, const cv::Mat& background, double threshold,
                          cv::Mat& mask);

// Per pixel and channel median of 8-bit frames of one size and type (the upper median for
// an even count).
void median_background(const std::vector<cv::Mat>& frames, cv::Mat& background);

class ForegroundExtractor : public NodeBase<ForegroundExtractor> {
 public:
  enum class Method { PerChannel, Euclidean, Mog2 };
  enum class Space { Gray, Bgr };
  enum class Learn { Mean, Median };
  static constexpr In<cv::Mat> kImage{0, "image"};
  static constexpr In<cv::Mat> kBackground{1, "background"};
  static constexpr Out<cv::Mat> kMask{0, "mask"};
  static constexpr Out<cv::Mat> kModel{1, "background"};
  static inline const Param<Method> kMethod{
      "method", {{"per_channel", Method::PerChannel}, {"euclidean", Method::Euclidean}, {"mog2", Method::Mog2}}};
  static inline const Param<Space> kSpace{"space", {{"gray", Space::Gray}, {"bgr", Space::Bgr}}};
  static inline const Param<ChannelCombine> kCombine{"combine", {{"any", ChannelCombine::Any}, {"all", ChannelCombine::All}}};
  static inline const Param<double> kThreshold{"threshold"}, kLearnRate{"learn_rate"}, kVarThreshold{"var_threshold"};
  static inline const Param<InputPath> kBackgroundFile{"background"};
  static inline const Param<int> kLearnFrames{"learn_frames"}, kHistory{"history"};
  static inline const Param<Learn> kLearn{"learn", {{"mean", Learn::Mean}, {"median", Learn::Median}}};
  static inline const Param<bool> kDetectShadows{"detect_shadows"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  void set_background(const cv::Mat& background);
  void learn(const cv::Mat& image);
  void update(const cv::Mat& image, const cv::Mat& mask);

  Method method_ = Method::PerChannel;
  bool gray_ = false;
  ChannelCombine combine_ = ChannelCombine::All;
  double threshold_ = 30;
  int learn_frames_ = 0, learned_ = 0;
  bool learn_median_ = false;
  std::vector<cv::Mat> learning_;  // median: the frames seen so far
  double learn_rate_ = 0;

  cv::Mat port_background_;  // the last background packet seen (held: its data stays ours)
  cv::Mat background_;       // 8-bit BGR model; emitted, so replaced, never written to
  cv::Mat background_gray_;  // grey model when space = gray
  cv::Mat accumulator_;      // CV_32FC3: learning sum, or the running average
  cv::Mat image_gray_, update_mask_;
  cv::Ptr<cv::BackgroundSubtractorMOG2> mog2_;
  double mog2_rate_ = -1;
  MatPool pool_, model_pool_;
};

}  // namespace mxr
