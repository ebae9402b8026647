// Accuracy on the real CDnet highway set, when ../shared/data has it (tests run from the
// repo root). The full run with every method is graphs/eval/bgsub.json; this is its best
// chain on every 5th scored frame, so a regression shows up in ctest.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "nodes/eval/mask_metrics.hpp"
#include "nodes/extract/foreground.hpp"
#include "nodes/morph/morph.hpp"

namespace {

const std::string kData = "../shared/data/bgsub_cdnet_highway/";

std::string frame_path(const char* pattern, int i) {
  char name[64];
  std::snprintf(name, sizeof name, pattern, i);
  return kData + name;
}

}  // namespace

TEST_CASE("CDnet highway: median background, ForegroundExtractor1 (any), open + close") {
  if (!std::filesystem::exists(kData + "input/in000470.jpg")) {
    MESSAGE("skipped: " << kData << " is not there");
    return;
  }
  // Frames 1..469 are CDnet's background initialisation; every 4th is enough for a median.
  std::vector<cv::Mat> learning;
  for (int i = 1; i <= 469; i += 4) learning.push_back(cv::imread(frame_path("input/in%06d.jpg", i)));
  REQUIRE(learning.back().size() == cv::Size(320, 240));
  cv::Mat background;
  mxr::median_background(learning, background);

  const cv::Mat open_k = mxr::structuring_element(mxr::ElementShape::Rect, 3);
  const cv::Mat close_k = mxr::structuring_element(mxr::ElementShape::Ellipse, 7);
  mxr::MaskCounts total;
  cv::Mat mask, opened, closed;
  int frames = 0;
  for (int i = 470; i <= 1200; i += 5, ++frames) {
    const cv::Mat image = cv::imread(frame_path("input/in%06d.jpg", i));
    const cv::Mat truth = cv::imread(frame_path("groundtruth/gt%06d.png", i), cv::IMREAD_GRAYSCALE);
    REQUIRE(!image.empty());
    REQUIRE(!truth.empty());
    mxr::foreground_bgr(image, background, 20, mxr::ChannelCombine::Any, mask);
    mxr::morph(mask, mxr::MorphOp::Open, open_k, 1, opened);
    mxr::morph(opened, mxr::MorphOp::Close, close_k, 1, closed);
    total += mxr::count_mask(closed, truth, mxr::TruthEncoding::Cdnet);
  }
  const mxr::MaskScores s = mxr::mask_scores(total);
  MESSAGE(frames << " frames: V_C " << s.v_c << ", V_I " << s.v_i << ", F1 " << s.f1);
  // Issue goal: V_C >= 95% at V_I <= 15%.
  CHECK(s.v_c >= 0.95);
  CHECK(s.v_i <= 0.15);
}
