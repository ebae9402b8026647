#include "nodes/extract/foreground.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "nodes/io/image_files.hpp"
#include "nodes/types.hpp"

namespace mxr {

namespace {

void check_pair(const cv::Mat& image, const cv::Mat& background, int type, const char* what) {
  if (image.type() != type)
    throw Error(std::string("foreground extractor needs ") + what + " images, got " +
                describe(image));
  if (background.size() != image.size() || background.type() != image.type())
    throw Error("background is " + describe(background) + ", image is " + describe(image));
}

// Unsigned 8-bit |a - b| without widening, so the loops stay 16 or 32 lanes wide.
inline std::uint8_t absdiff(std::uint8_t a, std::uint8_t b) {
  return static_cast<std::uint8_t>(a > b ? a - b : b - a);
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void gray_row(const std::uint8_t* img, const std::uint8_t* bg, std::uint8_t* out, int n,
              std::uint8_t t) {
  for (int i = 0; i < n; ++i) out[i] = absdiff(img[i], bg[i]) > t ? 255 : 0;
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void bgr_any_row(const std::uint8_t* img, const std::uint8_t* bg, std::uint8_t* out, int n,
                 std::uint8_t t) {
  for (int i = 0; i < n; ++i) {
    const bool fg = (absdiff(img[3 * i], bg[3 * i]) > t) |
                    (absdiff(img[3 * i + 1], bg[3 * i + 1]) > t) |
                    (absdiff(img[3 * i + 2], bg[3 * i + 2]) > t);
    out[i] = fg ? 255 : 0;
  }
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void bgr_all_row(const std::uint8_t* img, const std::uint8_t* bg, std::uint8_t* out, int n,
                 std::uint8_t t) {
  for (int i = 0; i < n; ++i) {
    const bool fg = (absdiff(img[3 * i], bg[3 * i]) > t) &
                    (absdiff(img[3 * i + 1], bg[3 * i + 1]) > t) &
                    (absdiff(img[3 * i + 2], bg[3 * i + 2]) > t);
    out[i] = fg ? 255 : 0;
  }
}

__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
void euclidean_row(const std::uint8_t* img, const std::uint8_t* bg, std::uint8_t* out, int n,
                   int t2) {
  for (int i = 0; i < n; ++i) {
    const int db = img[3 * i] - bg[3 * i];
    const int dg = img[3 * i + 1] - bg[3 * i + 1];
    const int dr = img[3 * i + 2] - bg[3 * i + 2];
    out[i] = db * db + dg * dg + dr * dr > t2 ? 255 : 0;
  }
}

// Runs `row` over every row (or once over a continuous image) with pixel pointers.
template <class Row, class T>
void for_rows(const cv::Mat& image, const cv::Mat& background, cv::Mat& mask, Row row, T t) {
  mask.create(image.size(), CV_8UC1);
  if (image.isContinuous() && background.isContinuous() && mask.isContinuous()) {
    row(image.ptr<std::uint8_t>(), background.ptr<std::uint8_t>(), mask.ptr<std::uint8_t>(),
        static_cast<int>(image.total()), t);
    return;
  }
  for (int y = 0; y < image.rows; ++y)
    row(image.ptr<std::uint8_t>(y), background.ptr<std::uint8_t>(y), mask.ptr<std::uint8_t>(y),
        image.cols, t);
}

}  // namespace

void foreground_gray(const cv::Mat& image, const cv::Mat& background, int threshold,
                     cv::Mat& mask) {
  check_pair(image, background, CV_8UC1, "grey (CV_8UC1)");
  if (threshold >= 255) {
    mask.create(image.size(), CV_8UC1);
    mask.setTo(0);
    return;
  }
  for_rows(image, background, mask, gray_row, static_cast<std::uint8_t>(threshold));
}

void foreground_bgr(const cv::Mat& image, const cv::Mat& background, int threshold,
                    ChannelCombine combine, cv::Mat& mask) {
  check_pair(image, background, CV_8UC3, "8-bit BGR (CV_8UC3)");
  if (threshold >= 255) {
    mask.create(image.size(), CV_8UC1);
    mask.setTo(0);
    return;
  }
  const auto t = static_cast<std::uint8_t>(threshold);
  if (combine == ChannelCombine::Any)
    for_rows(image, background, mask, bgr_any_row, t);
  else
    for_rows(image, background, mask, bgr_all_row, t);
}

void foreground_euclidean(const cv::Mat& image, const cv::Mat& background, double threshold,
                          cv::Mat& mask) {
  check_pair(image, background, CV_8UC3, "8-bit BGR (CV_8UC3)");
  // sqrt(s) > t  <=>  s > floor(t^2) for an integer sum of squares s.
  const int t2 = static_cast<int>(std::floor(threshold * threshold));
  for_rows(image, background, mask, euclidean_row, t2);
}

void median_background(const std::vector<cv::Mat>& frames, cv::Mat& background) {
  if (frames.empty()) throw Error("median background of no frames");
  const cv::Mat& first = frames.front();
  for (const cv::Mat& f : frames)
    if (f.size() != first.size() || f.type() != first.type() || f.depth() != CV_8U)
      throw Error("median background needs 8-bit frames of one size: got " + describe(f) +
                  " after " + describe(first));
  background.create(first.size(), first.type());
  // nth_element over each value's samples: O(frames) per value, and it runs once.
  const int n = static_cast<int>(frames.size()), rank = n / 2;
  const int row_values = first.cols * first.channels();
  std::vector<std::uint8_t> column(static_cast<std::size_t>(n));
  for (int y = 0; y < first.rows; ++y) {
    std::uint8_t* out = background.ptr<std::uint8_t>(y);
    for (int x = 0; x < row_values; ++x) {
      for (int k = 0; k < n; ++k) column[k] = frames[k].ptr<std::uint8_t>(y)[x];
      std::nth_element(column.begin(), column.begin() + rank, column.end());
      out[x] = column[rank];
    }
  }
}

NodeSpec ForegroundExtractor::spec() {
  return NodeSpec("extract.foreground",
                  "ForegroundExtractor: mask of pixels that differ from a background (thesis 4.2.1)")
      .input(kImage, "image.bgr8", "image to classify")
      .latest_input(kBackground, "image.bgr8", "background image; the newest one is used")
      .output(kMask, "mask", "255 where the pixel is foreground")
      .output(kModel, "image.bgr8", "the background model this frame was compared with")
      .param(kMethod, Method::PerChannel,
             "per_channel = ForegroundExtractor1, euclidean = ForegroundExtractor2, mog2 = OpenCV MOG2")
      .param(kSpace, Space::Bgr, "per_channel: compare grey or BGR pixels")
      .param(kCombine, ChannelCombine::All,
             "per_channel in bgr: foreground when any or all channels exceed the threshold")
      .param(kThreshold, 30.0, "per_channel: channel difference; euclidean: BGR distance")
      .range(0, 442)
      .param(kBackgroundFile, "", "background image file (\"\" = none)")
      .param(kLearnFrames, 0, "learn the background from the first N frames (their masks are empty)")
      .range(0, 100000)
      .param(kLearn, Learn::Mean, "background of the learned frames: mean, or median (keeps them in memory)")
      .param(kLearnRate, 0.0,
             "running-average update of the background at background pixels (mog2: its learning rate, 0 = automatic)")
      .range(0, 1)
      .param(kHistory, 500, "mog2: frames in its history")
      .range(1, 100000)
      .param(kVarThreshold, 16.0, "mog2: squared Mahalanobis distance that makes a pixel foreground")
      .range(0, 10000)
      .param(kDetectShadows, true, "mog2: mark shadows (they are left out of the mask)");
}

void ForegroundExtractor::open(const Params& params, OpenContext&) {
  method_ = params.get(kMethod);
  gray_ = params.get(kSpace) == Space::Gray;
  combine_ = params.get(kCombine);
  threshold_ = params.get(kThreshold);
  learn_frames_ = params.get(kLearnFrames);
  learn_rate_ = params.get(kLearnRate);
  learn_median_ = params.get(kLearn) == Learn::Median;
  learned_ = 0;
  learning_.clear();
  if (method_ == Method::Mog2) {
    mog2_ = cv::createBackgroundSubtractorMOG2(params.get(kHistory), params.get(kVarThreshold),
                                               params.get(kDetectShadows));
    mog2_rate_ = learn_rate_ > 0 ? learn_rate_ : -1;
    return;
  }
  if (const std::string file = params.get(kBackgroundFile); !file.empty()) {
    set_background(read_image(file, PixelFormat::Bgr8));
  }
}

void ForegroundExtractor::set_background(const cv::Mat& background) {
  if (background.type() != CV_8UC3)
    throw Error("background must be 8-bit BGR (CV_8UC3), got " + describe(background));
  background_ = background.clone();
  if (gray_) cv::cvtColor(background_, background_gray_, cv::COLOR_BGR2GRAY);
  if (learn_rate_ > 0) background_.convertTo(accumulator_, CV_32F);
}

void ForegroundExtractor::learn(const cv::Mat& image) {
  if (learned_ > 0 && image.size() != accumulator_.size())
    throw Error("frame size changed while learning the background: " + describe(image));
  if (learned_ == 0) accumulator_ = cv::Mat::zeros(image.size(), CV_32FC3);
  if (learn_median_)
    learning_.push_back(image);  // packets are immutable: holding the reference is enough
  else
    cv::accumulate(image, accumulator_);
  if (++learned_ < learn_frames_) return;
  if (learn_median_) {
    median_background(learning_, background_);
    learning_.clear();
    learning_.shrink_to_fit();
    background_.convertTo(accumulator_, CV_32F);
  } else {
    accumulator_ *= 1.0 / learned_;
    accumulator_.convertTo(background_, CV_8U);  // rounds to nearest
  }
  if (gray_) cv::cvtColor(background_, background_gray_, cv::COLOR_BGR2GRAY);
}

void ForegroundExtractor::update(const cv::Mat& image, const cv::Mat& mask) {
  // Selective update: foreground pixels would drag the model towards the objects.
  cv::bitwise_not(mask, update_mask_);
  cv::accumulateWeighted(image, accumulator_, learn_rate_, update_mask_);
  background_ = model_pool_.acquire(image.size(), CV_8UC3);
  accumulator_.convertTo(background_, CV_8U);
  if (gray_) cv::cvtColor(background_, background_gray_, cv::COLOR_BGR2GRAY);
}

void ForegroundExtractor::process(Context& ctx) {
  const cv::Mat& image = ctx.in(kImage);
  if (image.type() != CV_8UC3)
    throw Error("image must be 8-bit BGR (CV_8UC3), got " + describe(image));
  cv::Mat mask = pool_.acquire(image.size(), CV_8UC1);

  if (method_ == Method::Mog2) {
    mog2_->apply(image, mask, mog2_rate_);
    cv::threshold(mask, mask, 254, 255, cv::THRESH_BINARY);  // 127 = shadow -> background
    ctx.emit(kMask, std::move(mask));
    cv::Mat model = model_pool_.acquire(image.size(), CV_8UC3);
    mog2_->getBackgroundImage(model);
    ctx.emit(kModel, std::move(model));
    return;
  }

  if (const cv::Mat* port = ctx.get(kBackground); port != nullptr && port->data != port_background_.data) {
    port_background_ = *port;
    set_background(*port);
  }
  if (background_.empty()) {
    if (learned_ >= learn_frames_)
      throw Error("no background: connect the 'background' input, set the 'background' "
                  "file, or learn it with learn_frames > 0");
    learn(image);
    mask.setTo(0);
    ctx.emit(kMask, std::move(mask));
    return;
  }

  if (method_ == Method::Euclidean) {
    foreground_euclidean(image, background_, threshold_, mask);
  } else if (gray_) {
    cv::cvtColor(image, image_gray_, cv::COLOR_BGR2GRAY);
    foreground_gray(image_gray_, background_gray_, static_cast<int>(threshold_), mask);
  } else {
    foreground_bgr(image, background_, static_cast<int>(threshold_), combine_, mask);
  }
  ctx.emit(kModel, background_);
  if (learn_rate_ > 0) update(image, mask);
  ctx.emit(kMask, std::move(mask));
}

}  // namespace mxr
