// eval.disparity on maps with known errors, the occlusion mask from right-view truth,
// and mxr's block matcher against cv::StereoBM on the real Middlebury pairs.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/eval/disparity_metrics.hpp"
#include "nodes/register_all.hpp"
#include "nodes/stereo/block_match.hpp"
#include "nodes/stereo/sgm.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"
#include "tests/stereo/synthetic.hpp"

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

const mxr::Registry& registry() {
  static const mxr::Registry r = [] {
    mxr::Registry reg;
    mxr::register_vision_types(reg.port_types());
    mxr::register_eval_nodes(reg);
    return reg;
  }();
  return r;
}

// 8-bit GT (0 = unknown) to float px.
cv::Mat read_truth(const std::string& path, double scale) {
  const cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  cv::Mat out;
  raw.convertTo(out, CV_32F, 1.0 / scale);
  out.setTo(kNaN, raw == 0);
  return out;
}

}  // namespace

TEST_CASE("eval.disparity: bad-t, MAE and density on a map with known errors") {
  // 10 known pixels: 4 exact, 2 off by 1.5, 1 off by 3, 1 off by 5, 2 missing; 2 unknown.
  cv::Mat truth(1, 12, CV_32FC1, cv::Scalar(10)), est(1, 12, CV_32FC1, cv::Scalar(10));
  truth.at<float>(10) = truth.at<float>(11) = kNaN;
  est.at<float>(4) = 11.5f;
  est.at<float>(5) = 8.5f;
  est.at<float>(6) = 13;
  est.at<float>(7) = 5;
  est.at<float>(8) = est.at<float>(9) = kNaN;
  const auto c = mxr::count_disparity(est, truth);
  CHECK(c.scored == 10);
  CHECK(c.estimated == 8);
  const auto s = mxr::disparity_scores(c);
  CHECK(s.bad[0] == doctest::Approx(60));  // 4 wrong + 2 missing of 10
  CHECK(s.bad[1] == doctest::Approx(40));
  CHECK(s.bad[2] == doctest::Approx(30));
  CHECK(s.bad_valid[0] == doctest::Approx(50));
  CHECK(s.mae == doctest::Approx((1.5 + 1.5 + 3 + 5) / 8));
  CHECK(s.density == doctest::Approx(80));
  cv::Mat mask = cv::Mat::zeros(1, 12, CV_8UC1);
  mask.colRange(0, 5).setTo(255);
  const auto m = mxr::disparity_scores(mxr::count_disparity(est, truth, mask));
  CHECK(m.bad[0] == doctest::Approx(20));
  CHECK_THROWS_AS(mxr::count_disparity(est, cv::Mat(2, 12, CV_32FC1)), mxr::Error);
}

TEST_CASE("eval.disparity: non-occluded mask from the right view's truth") {
  const auto scene = mxr::test::planes_with_patch({200, 100}, 5, 20, {80, 20, 60, 60});
  // Right-view truth: the disparity of the surface each right pixel sees.
  cv::Mat right(scene.disparity.size(), CV_32FC1, cv::Scalar(5));
  right(cv::Rect(60, 20, 60, 60)).setTo(20);
  cv::Mat mask;
  mxr::nonoccluded_mask(scene.disparity, right, 1.0, mask);
  cv::Mat expected = ~scene.occluded;
  expected.colRange(0, 5).setTo(0);  // matches left of the right image's edge
  CHECK(cv::countNonZero(mask != expected) == 0);
}

TEST_CASE("eval.disparity node: per-frame bad-2 and the pooled JSON summary") {
  const auto dir = std::filesystem::temp_directory_path() / "mxr_test_stereo";
  const std::string out = (dir / "eval_disparity.json").string();
  std::filesystem::remove(out);
  mxr::NodeRunner r(registry(), "eval.disparity", {{"path", out}, {"name", "test"}});
  cv::Mat truth(4, 4, CV_32FC1, cv::Scalar(8)), est = truth.clone();
  est.row(0).setTo(12);  // 4 of 16 off by 4
  cv::Mat mask = cv::Mat::zeros(4, 4, CV_8UC1);
  mask.rowRange(1, 4).setTo(255);
  for (int seq = 0; seq < 2; ++seq) {
    r.push("disparity", est, seq);
    r.push("truth", truth, seq);
    r.push("mask", mask, seq);
  }
  r.run();
  r.close();
  CHECK(r.output<double>("bad2", 0) == doctest::Approx(25));
  std::ifstream file(out);
  const mxr::json j = mxr::json::parse(file);
  CHECK(j["frames"] == 2);
  CHECK(j["all"]["pixels"] == 32);
  CHECK(j["all"]["bad2"].get<double>() == doctest::Approx(25));
  CHECK(j["all"]["bad4"].get<double>() == doctest::Approx(0));
  CHECK(j["nonocc"]["bad1"].get<double>() == doctest::Approx(0));
}

TEST_CASE("block_match on the Middlebury pairs: cv::StereoBM's error or less, same window, range, prefilter, postfilters") {
  const std::string dir = "../shared/data/stereo_gt/";
  if (!std::filesystem::exists(dir + "cones/im2.png")) {
    MESSAGE("skipped: " << dir << " is absent");
    return;
  }
  struct Pair {
    const char *name, *left, *right, *truth;
    double scale;
    int min_disparity, num_disparities;
  };
  const Pair pairs[] = {{"cones", "cones/im2.png", "cones/im6.png", "cones/disp2.pgm", 4, 0, 64},
                        {"aloe", "aloe/aloeL.jpg", "aloe/aloeR.jpg", "aloe/aloeGT.png", 1, 32, 192}};
  for (const Pair& pair : pairs) {
    const cv::Mat left = cv::imread(dir + pair.left, cv::IMREAD_GRAYSCALE);
    const cv::Mat right = cv::imread(dir + pair.right, cv::IMREAD_GRAYSCALE);
    const cv::Mat truth = read_truth(dir + pair.truth, pair.scale);
    REQUIRE(!left.empty());
    // The defaults, and the postfilters as people configure them (uniqueness 10, speckle
    // window 100 within 2 px, left-right check 1 px).
    for (bool postfilters : {false, true})
      for (int block : {9, 15})
        for (auto prefilter : {mxr::stereo::Prefilter::XSobel, mxr::stereo::Prefilter::NormalizedResponse}) {
          mxr::stereo::BlockMatchParams p;
          p.num_disparities = pair.num_disparities;
          p.min_disparity = pair.min_disparity;
          p.block_size = block;
          p.prefilter = prefilter;
          if (postfilters) {
            p.uniqueness_ratio = 10;
            p.speckle_window = 100;
            p.speckle_range = 2;
            p.lr_check = 1;
          }
          cv::Mat mine;
          mxr::stereo::BlockMatcher(p).compute(left, right, mine);
          auto bm = cv::StereoBM::create(p.num_disparities, block);
          bm->setMinDisparity(p.min_disparity);
          bm->setPreFilterType(prefilter == mxr::stereo::Prefilter::XSobel
                                   ? cv::StereoBM::PREFILTER_XSOBEL
                                   : cv::StereoBM::PREFILTER_NORMALIZED_RESPONSE);
          bm->setTextureThreshold(p.texture_threshold);
          bm->setUniquenessRatio(p.uniqueness_ratio);
          bm->setSpeckleWindowSize(p.speckle_window);
          bm->setSpeckleRange(16 * p.speckle_range);
          bm->setDisp12MaxDiff(p.lr_check);
          cv::Mat fixed, theirs;
          bm->compute(left, right, fixed);
          fixed.convertTo(theirs, CV_32F, 1.0 / 16);
          theirs.setTo(kNaN, fixed <= (p.min_disparity - 1) * 16);
          const auto a = mxr::disparity_scores(mxr::count_disparity(mine, truth));
          const auto b = mxr::disparity_scores(mxr::count_disparity(theirs, truth));
          const char* pf = prefilter == mxr::stereo::Prefilter::XSobel ? "xsobel" : "normalized_response";
          MESSAGE(std::string(pair.name) << " " << block << "x" << block << " " << std::string(pf)
                                         << std::string(postfilters ? " postfilters" : "") << ": mxr bad-1 " << a.bad[0]
                                         << " bad-2 " << a.bad[1] << " density " << a.density
                                         << " | StereoBM bad-1 " << b.bad[0] << " bad-2 " << b.bad[1]
                                         << " density " << b.density);
          CAPTURE(std::string(pair.name));
          CAPTURE(std::string(pf));
          CAPTURE(block);
          CAPTURE(postfilters);
          // xsobel: at most StereoBM's error. normalized_response: mxr's prefilter is its own
          // (not StereoBM's), measured within half a point of it.
          const double slack = prefilter == mxr::stereo::Prefilter::XSobel ? 0 : 0.5;
          CHECK(a.bad[0] <= b.bad[0] + slack);
          CHECK(a.bad[1] <= b.bad[1] + slack);
        }
  }
}

TEST_CASE("sgm on the Middlebury pairs: within 1.5x of Hirschmueller's SGM on Cones, better than cv::StereoSGBM") {
  const std::string dir = "../shared/data/stereo_gt/";
  if (!std::filesystem::exists(dir + "cones/im2.png")) {
    MESSAGE("skipped: " << dir << " is absent");
    return;
  }
  const cv::Mat left = cv::imread(dir + "cones/im2.png"), right = cv::imread(dir + "cones/im6.png");
  const cv::Mat truth = read_truth(dir + "cones/disp2.pgm", 4);
  cv::Mat nonocc;
  mxr::nonoccluded_mask(truth, read_truth(dir + "cones/disp6.pgm", 4), 1.0, nonocc);
  REQUIRE(!left.empty());
  cv::Mat grey_left, grey_right, mine, fixed, theirs;
  cv::cvtColor(left, grey_left, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right, grey_right, cv::COLOR_BGR2GRAY);
  mxr::stereo::SgmParams p;
  p.num_disparities = 64;
  mxr::stereo::SemiGlobalMatcher(p).compute(grey_left, grey_right, mine);
  // graphs/eval/stereo.json's cv::StereoSGBM settings.
  cv::StereoSGBM::create(0, 64, 5, 8 * 3 * 25, 32 * 3 * 25, 1, 31, 10, 100, 32)->compute(left, right, fixed);
  fixed.convertTo(theirs, CV_32F, 1.0 / 16);
  theirs.setTo(kNaN, fixed < 0);
  const double sgm = mxr::disparity_scores(mxr::count_disparity(mine, truth, nonocc)).bad[0];
  const double sgbm = mxr::disparity_scores(mxr::count_disparity(theirs, truth, nonocc)).bad[0];
  MESSAGE("Cones non-occluded bad-1: mxr sgm " << sgm << " %, cv::StereoSGBM " << sgbm
                                               << " %, Hirschmueller's SGM 3.06 %");
  CHECK(sgm <= 1.5 * 3.06);
  CHECK(sgm <= 3.9);  // issue 13: the speed may not cost accuracy
  CHECK(sgm < sgbm);
}
