// source.synthetic_ar: its truth agrees with what it draws (disparity, hand mask, hand
// sphere, tag pose), and a frame is a function of the seed and its number.
#include <doctest/doctest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "nodes/io/synthetic_ar.hpp"
#include "nodes/marker/apriltag_detector.hpp"

using namespace mxr;

namespace {

// Frame 80: the hand rests on the right arrow's spot beside the tag.
constexpr std::int64_t kOnArrow = 80;

cv::Point2d project(const Rig& rig, const cv::Point3d& p) {
  return {rig.focal() * p.x / p.z + rig.P1.at<double>(0, 2), rig.focal() * p.y / p.z + rig.P1.at<double>(1, 2)};
}

// Median |left(x, y) - right(x - d(x, y) - shift, y)| over the grey of the table pixels
// (hand mask off, a margin from where the hand's occlusion could reach).
double median_match_error(const SyntheticArFrame& f, double shift) {
  cv::Mat gl, gr;
  cv::cvtColor(f.left, gl, cv::COLOR_BGR2GRAY);
  cv::cvtColor(f.right, gr, cv::COLOR_BGR2GRAY);
  cv::Mat near_hand;
  cv::dilate(f.hand_mask, near_hand, cv::Mat(), {-1, -1}, 40);
  std::vector<double> errors;
  for (int y = 0; y < gl.rows; y += 3)
    for (int x = 80; x < gl.cols; x += 3) {
      if (near_hand.at<std::uint8_t>(y, x)) continue;
      const double xr = x - f.disparity.at<float>(y, x) - shift;
      const int x0 = static_cast<int>(std::floor(xr));
      if (x0 < 0 || x0 + 1 >= gr.cols) continue;
      const double a = xr - x0;
      const double seen = (1 - a) * gr.at<std::uint8_t>(y, x0) + a * gr.at<std::uint8_t>(y, x0 + 1);
      errors.push_back(std::abs(gl.at<std::uint8_t>(y, x) - seen));
    }
  REQUIRE(errors.size() > 10000);
  std::nth_element(errors.begin(), errors.begin() + static_cast<std::ptrdiff_t>(errors.size() / 2), errors.end());
  return errors[errors.size() / 2];
}

}  // namespace

TEST_CASE("synthetic AR: the views agree with the true disparity") {
  const SyntheticArRenderer scene{SyntheticArOptions{}};
  SyntheticArFrame f;
  scene.render(kOnArrow, f);
  // Noise of 2 grey levels in each view: the true disparity matches to about that; a few
  // pixels off, the table's texture (smooth over a pixel, after the lens blur) makes it
  // clearly worse (so the check can fail).
  const double at_truth = median_match_error(f, 0), off = median_match_error(f, 3);
  MESSAGE("median |left - right(x - d)|: " << at_truth << " at the truth, " << off << " 3 px off");
  CHECK(at_truth < 2.0);
  CHECK(off > 2 * at_truth);
}

TEST_CASE("synthetic AR: hand mask, hand sphere and disparity describe the same hand") {
  const SyntheticArRenderer scene{SyntheticArOptions{}};
  SyntheticArFrame f;
  scene.render(kOnArrow, f);
  REQUIRE(f.hand_seen);
  const Rig& rig = scene.rig();
  // The true bounding sphere's image holds every hand pixel, and its centre projects
  // inside the mask's box.
  const cv::Point2d c = project(rig, f.hand.centre);
  const double r_px = rig.focal() * f.hand.radius / (f.hand.centre.z - f.hand.radius);
  cv::Mat hand_pixels;
  cv::findNonZero(f.hand_mask, hand_pixels);
  const cv::Rect box = cv::boundingRect(hand_pixels);
  CHECK(box.contains(cv::Point(c)));
  for (int i = 0; i < static_cast<int>(hand_pixels.total()); ++i) {
    const cv::Point p = hand_pixels.at<cv::Point>(i);
    REQUIRE(std::hypot(p.x - c.x, p.y - c.y) <= r_px + 1);
  }
  // On the hand the true disparity is nearer than the sphere's far side and farther than
  // its near side: f B / (Z + r) <= d <= f B / (Z - r).
  const double fB = rig.focal() * rig.baseline();
  const double dist = cv::norm(cv::Vec3d(f.hand.centre));
  for (int i = 0; i < static_cast<int>(hand_pixels.total()); i += 7) {
    const cv::Point p = hand_pixels.at<cv::Point>(i);
    const double d = f.disparity.at<float>(p);
    CHECK(d >= fB / (dist + f.hand.radius) * 0.98);
    CHECK(d <= fB / (f.hand.centre.z - f.hand.radius));
  }
  // The hand is skin against a beige table: the mask's pixels are redder.
  const cv::Scalar on_hand = cv::mean(f.left, f.hand_mask), off_hand = cv::mean(f.left, ~f.hand_mask);
  CHECK(on_hand[2] - on_hand[0] > off_hand[2] - off_hand[0] + 30);
}

TEST_CASE("synthetic AR: the tag drawn is the tag36h11 code, at its true pose") {
  SyntheticArOptions o;
  o.tag_id = 5;
  const SyntheticArRenderer scene{o};
  SyntheticArFrame f;
  scene.render(0, f);  // the hand is not in view yet
  REQUIRE(f.tag_seen);
  CHECK_FALSE(f.hand_seen);
  cv::Mat gray;
  cv::cvtColor(f.left, gray, cv::COLOR_BGR2GRAY);
  marker::AprilTagDetector detector{marker::AprilTagConfig{}};
  Markers found;
  detector.detect(gray, found);
  REQUIRE(found.size() == 1);
  CHECK(found[0].id == 5);
  const Marker& truth = scene.tag();
  for (int i = 0; i < 4; ++i) {
    CAPTURE(i);
    CHECK(cv::norm(found[0].corners[i] - truth.corners[i]) < 0.7);
  }
}

TEST_CASE("synthetic AR: a frame is a function of the seed and its number") {
  const SyntheticArRenderer a{SyntheticArOptions{}}, b{SyntheticArOptions{}};
  SyntheticArOptions other;
  other.seed = 8;
  const SyntheticArRenderer c{other};
  SyntheticArFrame fa, fb, fc, later;
  a.render(kOnArrow, fa);
  a.render(kOnArrow + 1, later);
  b.render(kOnArrow, fb);
  c.render(kOnArrow, fc);
  CHECK(cv::norm(fa.left, fb.left, cv::NORM_INF) == 0);
  CHECK(cv::norm(fa.right, fb.right, cv::NORM_INF) == 0);
  CHECK(cv::norm(fa.disparity, fb.disparity, cv::NORM_INF) == 0);
  CHECK(cv::norm(fa.hand_mask, fb.hand_mask, cv::NORM_INF) == 0);
  CHECK(cv::norm(fa.left, fc.left, cv::NORM_INF) > 0);      // another seed: other texture and noise
  CHECK(cv::norm(fa.left, later.left, cv::NORM_INF) > 0);   // another frame: other noise
  // Rendering the same frame again after others gives it back exactly.
  SyntheticArFrame again;
  a.render(kOnArrow, again);
  CHECK(cv::norm(fa.left, again.left, cv::NORM_INF) == 0);
}

TEST_CASE("synthetic AR: leaving out the right view and the truth keeps the left view bit for bit") {
  const SyntheticArRenderer scene{SyntheticArOptions{}};
  for (std::int64_t n : {std::int64_t{0}, kOnArrow}) {
    CAPTURE(n);
    SyntheticArFrame all, left_only, no_truth;
    scene.render(n, all);
    scene.render(n, left_only, {.right = false, .truth = false});
    scene.render(n, no_truth, {.right = true, .truth = false});
    CHECK(cv::norm(all.left, left_only.left, cv::NORM_INF) == 0);
    CHECK(cv::norm(all.left, no_truth.left, cv::NORM_INF) == 0);
    CHECK(cv::norm(all.right, no_truth.right, cv::NORM_INF) == 0);
    CHECK(left_only.right.empty());
    CHECK(left_only.disparity.empty());
    CHECK(left_only.hand_mask.empty());
    CHECK_FALSE(left_only.hand_seen);
    CHECK_FALSE(left_only.tag_seen);
  }
  // The full frame says what the parts left out would have: frame 0 sees the tag, 80 the hand.
  SyntheticArFrame f0, f80;
  scene.render(0, f0);
  scene.render(kOnArrow, f80);
  CHECK(f0.tag_seen);
  CHECK(f80.hand_seen);
}
