#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "nodes/eval/mask_metrics.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"

namespace {

mxr::Registry eval_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_eval_nodes(r);
  return r;
}

// A 10x10 truth with a 4x4 object (16 px); the prediction finds 12 of them and 6 wrong ones.
struct Case {
  cv::Mat truth = cv::Mat::zeros(10, 10, CV_8UC1), mask = cv::Mat::zeros(10, 10, CV_8UC1);
  Case() {
    truth(cv::Rect(2, 2, 4, 4)).setTo(255);
    mask(cv::Rect(2, 2, 4, 3)).setTo(255);  // 12 true positives
    mask(cv::Rect(7, 7, 3, 2)).setTo(255);  // 6 false positives
  }
};

}  // namespace

TEST_CASE("count_mask and mask_scores: binary truth") {
  Case c;
  const mxr::MaskCounts n = mxr::count_mask(c.mask, c.truth, mxr::TruthEncoding::Binary);
  CHECK(n.tp == 12);
  CHECK(n.fn == 4);
  CHECK(n.fp == 6);
  CHECK(n.tn == 100 - 12 - 4 - 6);
  const mxr::MaskScores s = mxr::mask_scores(n);
  CHECK(s.v_c == doctest::Approx(12.0 / 16));
  CHECK(s.v_i == doctest::Approx(6.0 / 16));
  CHECK(s.precision == doctest::Approx(12.0 / 18));
  CHECK(s.recall == doctest::Approx(0.75));
  CHECK(s.f1 == doctest::Approx(2 * (12.0 / 18) * 0.75 / (12.0 / 18 + 0.75)));
  // Nothing to find: V_C and V_I are undefined, not 0 or infinite.
  const mxr::MaskScores none = mxr::mask_scores(mxr::count_mask(c.mask, cv::Mat::zeros(10, 10, CV_8UC1),
                                                                mxr::TruthEncoding::Binary));
  CHECK(std::isnan(none.v_c));
  CHECK(std::isnan(none.v_i));
}

TEST_CASE("count_mask: CDnet labels and a region of interest") {
  Case c;
  cv::Mat truth = c.truth.clone();
  truth(cv::Rect(7, 7, 1, 2)).setTo(50);   // 2 shadow pixels called foreground: false positives
  truth(cv::Rect(8, 7, 1, 2)).setTo(170);  // unknown motion: not scored
  truth(cv::Rect(0, 0, 10, 1)).setTo(85);  // outside the ROI: not scored
  const mxr::MaskCounts n = mxr::count_mask(c.mask, truth, mxr::TruthEncoding::Cdnet);
  CHECK(n.tp == 12);
  CHECK(n.fn == 4);
  CHECK(n.fp == 4);
  CHECK(n.tn == 100 - 10 - 2 - 12 - 4 - 4);
  CHECK(n.shadow == 2);
  CHECK(n.shadow_fp == 2);
  cv::Mat roi = cv::Mat::zeros(10, 10, CV_8UC1);
  roi(cv::Rect(0, 0, 6, 10)).setTo(255);  // left part: the object, none of the false positives
  const mxr::MaskCounts in_roi = mxr::count_mask(c.mask, truth, mxr::TruthEncoding::Cdnet, roi);
  CHECK(in_roi.tp == 12);
  CHECK(in_roi.fp == 0);
  CHECK_THROWS_AS(mxr::count_mask(c.mask, cv::Mat::zeros(9, 10, CV_8UC1), mxr::TruthEncoding::Binary),
                  mxr::Error);
}

TEST_CASE("bbox_matches: thesis 5.2.2 alpha_w, alpha_h < 0.25") {
  cv::Mat fg = cv::Mat::zeros(100, 100, CV_8UC1);
  fg(cv::Rect(10, 10, 40, 20)).setTo(255);
  fg(cv::Rect(70, 70, 10, 10)).setTo(255);
  CHECK(mxr::bbox_matches(cv::Rect(10, 10, 40, 20), fg));
  CHECK(mxr::bbox_matches(cv::Rect(8, 12, 49, 16), fg));   // 0.225 and 0.2 off
  CHECK_FALSE(mxr::bbox_matches(cv::Rect(8, 12, 50, 16), fg));  // alpha_w = 0.25
  CHECK(mxr::bbox_matches(cv::Rect(71, 71, 9, 9), fg));    // the other object
  CHECK_FALSE(mxr::bbox_matches(cv::Rect(0, 60, 40, 20), fg));  // right size, wrong place
}

TEST_CASE("eval.mask node: per-frame outputs and the JSON summary at close") {
  const mxr::Registry reg = eval_registry();
  const auto out = std::filesystem::temp_directory_path() / "mxr_test_eval_mask" / "summary.json";
  std::filesystem::remove(out);
  Case c;
  mxr::NodeRunner r(reg, "eval.mask", {{"path", out.string()}, {"name", "case"}, {"per_frame", true}});
  r.push("mask", c.mask, 1);
  r.push("truth", c.truth, 1);
  r.push("blobs", mxr::Blobs2d{mxr::Blob2d{cv::Rect(2, 2, 4, 4), {}, {}, 9}}, 1);
  r.push("mask", c.truth, 2);  // a perfect frame
  r.push("truth", c.truth, 2);
  r.push("blobs", mxr::Blobs2d{}, 2);  // but no blob
  r.run();
  CHECK(r.output<double>("v_c", 0) == doctest::Approx(0.75));
  CHECK(r.output<double>("v_i", 1) == 0);
  r.close();
  std::ifstream file(out);
  REQUIRE(file.good());
  const mxr::json j = mxr::json::parse(file);
  CHECK(j["name"] == "case");
  CHECK(j["frames"] == 2);
  CHECK(j["pooled"]["tp"] == 28);
  CHECK(j["pooled"]["fp"] == 6);
  CHECK(j["pooled"]["v_c"].get<double>() == doctest::Approx(28.0 / 32));
  CHECK(j["mean_per_frame"]["v_c"].get<double>() == doctest::Approx((0.75 + 1) / 2));
  CHECK(j["mean_per_frame"]["v_i"].get<double>() == doctest::Approx((6.0 / 16) / 2));
  CHECK(j["bbox"]["frames"] == 2);
  CHECK(j["bbox"]["success"] == 1);  // frame 2 has no blob
  CHECK(j["per_frame"].size() == 2);
}

TEST_CASE("eval.mask node: a summary that cannot be written is a load error") {
  const mxr::Registry reg = eval_registry();
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "eval.mask", {{"path", "/proc/no/such/dir/x.json"}}),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "eval.mask", {{"truth_encoding", "coco"}}), mxr::Error);
}
