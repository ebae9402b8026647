// ArucoSearch against cv::aruco::detectMarkers: the same ids and corners, to the bit, in the
// same order, on rendered marker scenes, on scenes with no marker, and on the real photos
// of ../shared/data; and its adaptive threshold against cv::adaptiveThreshold.
#include <doctest/doctest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "nodes/marker/aruco_search.hpp"
#include "runtime/error.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::marker;

namespace {

const mxr::CameraModel kCamera = mxr::pinhole_camera(700, 700, 319.5, 239.5);

// Random images in three textures: uniform noise, Gaussian noise, and blurred noise (whose
// window means sit near the pixels, where a rounding slip would show).
cv::Mat noise_image(int rows, int cols, int texture, cv::RNG& rng) {
  cv::Mat image(rows, cols, CV_8UC1);
  if (texture == 0) rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  if (texture >= 1) rng.fill(image, cv::RNG::NORMAL, 128, 40);
  if (texture == 2) cv::GaussianBlur(image, image, cv::Size(7, 7), 2.5);
  return image;
}

// Runs both and checks they agree; returns how many markers they found.
std::size_t check_same(const cv::Mat& gray, int dictionary, int refinement) {
  auto dict = cv::aruco::getPredefinedDictionary(dictionary);
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = refinement;
  std::vector<std::vector<cv::Point2f>> want, got;
  std::vector<int> want_ids, got_ids;
  cv::aruco::detectMarkers(gray, dict, want, want_ids, params);
  // detectMarkers writes to its params (it zeroes the Aruco3 ones): the search gets its own.
  auto search_params = cv::aruco::DetectorParameters::create();
  search_params->cornerRefinementMethod = refinement;
  ArucoSearch search(dict, search_params);
  for (int run = 0; run < 2; ++run) {  // the second run reuses the first one's buffers
    search.detect(gray, got, got_ids);
    REQUIRE(got_ids == want_ids);
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < want.size(); ++i) {
      CAPTURE(i);
      CHECK(got[i] == want[i]);
    }
  }
  return want_ids.size();
}

}  // namespace

TEST_CASE("mean_threshold_inv is cv::adaptiveThreshold (mean, binary inverted) to the bit") {
  cv::RNG rng(20261225);
  BoxSums sums;
  cv::Mat got, want;
  long checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    // Images narrower and shorter than the windows too, where the border replicates.
    const int rows = trial < 12 ? 1 + trial % 4 : rng.uniform(1, 120);
    const int cols = trial < 12 ? 1 + trial / 4 * 7 : rng.uniform(1, 160);
    const cv::Mat image = noise_image(rows, cols, trial % 3, rng);
    sums.compute(image, 31);
    for (int window = 3; window <= 31; window += 2)
      for (double constant : {7.0, 0.0, -3.0, 6.5, 20.0}) {
        CAPTURE(rows);
        CAPTURE(cols);
        CAPTURE(window);
        CAPTURE(constant);
        mean_threshold_inv(image, sums, window, constant, got);
        cv::adaptiveThreshold(image, want, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV,
                              window, constant);
        REQUIRE(cv::countNonZero(got != want) == 0);
        checked += cv::countNonZero(want);
      }
  }
  CHECK(checked > 0);  // the images were thresholded to something, not all black

  // A bright 4099 x 2400 frame: its integral passes 2^31 and wraps (and 4099 is no multiple
  // of the SIMD width: the scalar tail reads the largest sums).
  cv::Mat bright(2400, 4099, CV_8UC1);
  rng.fill(bright, cv::RNG::UNIFORM, 200, 256);
  sums.compute(bright, 23);
  REQUIRE(cv::sum(sums.padded)[0] > 2147483647.0);
  for (int window : {3, 23}) {
    mean_threshold_inv(bright, sums, window, 7, got);
    cv::adaptiveThreshold(bright, want, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV,
                          window, 7);
    CHECK(cv::countNonZero(got != want) == 0);
  }
}

TEST_CASE("ArucoSearch finds rendered markers exactly as detectMarkers does") {
  const int dictionaries[] = {cv::aruco::DICT_4X4_50, cv::aruco::DICT_6X6_250,
                              cv::aruco::DICT_7X7_1000, cv::aruco::DICT_ARUCO_ORIGINAL,
                              cv::aruco::DICT_APRILTAG_36h11};
  cv::RNG rng(7);
  std::size_t found = 0;
  for (int scene = 0; scene < 30; ++scene) {
    const int dictionary = dictionaries[scene % 5];
    CAPTURE(scene);
    cv::Mat image(480, 640, CV_8UC1, cv::Scalar(rng.uniform(150, 250)));
    // Three markers at random poses and distances, some small, some steep, some cut by
    // the image border; one of them touching another's quiet zone now and then.
    for (int k = 0; k < 3; ++k) {
      const cv::Matx33d r =
          synth::rotation_deg(rng.uniform(-60., 60.), rng.uniform(-60., 60.), rng.uniform(0., 360.));
      const cv::Vec3d t(rng.uniform(-0.25, 0.25), rng.uniform(-0.18, 0.18), rng.uniform(0.4, 2.0));
      synth::draw(image, synth::aruco(rng.uniform(0, 50), 0.1, r, t, dictionary), kCamera);
    }
    synth::degrade(image, rng.uniform(0., 1.5), rng.uniform(0., 6.), scene);
    found += check_same(image, dictionary, cv::aruco::CORNER_REFINE_NONE);
    found += check_same(image, dictionary, cv::aruco::CORNER_REFINE_SUBPIX);
  }
  MESSAGE("markers both found in 30 scenes, two refinements: ", found);
  CHECK(found > 60);  // most markers were found: the comparison saw real detections
}

TEST_CASE("ArucoSearch rejects what detectMarkers rejects in scenes with no marker") {
  cv::RNG rng(11);
  for (int texture = 0; texture < 3; ++texture) {
    CHECK(check_same(noise_image(480, 640, texture, rng), cv::aruco::DICT_6X6_250,
                     cv::aruco::CORNER_REFINE_NONE) == 0);
  }
  // A checkerboard: many squares, none a marker.
  cv::Mat board(480, 640, CV_8UC1);
  for (int y = 0; y < board.rows; ++y)
    for (int x = 0; x < board.cols; ++x) board.at<uchar>(y, x) = ((x / 40 + y / 40) % 2) ? 230 : 20;
  CHECK(check_same(board, cv::aruco::DICT_4X4_50, cv::aruco::CORNER_REFINE_NONE) == 0);
  // Images too small to hold a marker.
  for (cv::Size size : {cv::Size(1, 1), cv::Size(7, 3), cv::Size(40, 30)})
    check_same(noise_image(size.height, size.width, 2, rng), cv::aruco::DICT_6X6_250,
               cv::aruco::CORNER_REFINE_SUBPIX);
}

TEST_CASE("ArucoSearch agrees with detectMarkers on the real photos of ../shared/data") {
  namespace fs = std::filesystem;
  const fs::path data = "../shared/data";
  if (!fs::exists(data / "markers")) {
    MESSAGE("skipped: ../shared/data/markers is absent");
    return;
  }
  // The marker photos, in the dictionaries they show, and photos of anything else.
  const std::vector<std::pair<fs::path, int>> sets = {
      {data / "markers/aruco_photos", cv::aruco::DICT_6X6_250},
      {data / "markers/apriltag_photos", cv::aruco::DICT_APRILTAG_36h11},
      {data / "stereo_calib_chessboard", cv::aruco::DICT_6X6_250},
      {data / "stereo_gt", cv::aruco::DICT_4X4_50},
  };
  std::size_t photos = 0, found = 0;
  for (const auto& [dir, dictionary] : sets) {
    if (!fs::exists(dir)) continue;
    for (const auto& entry : fs::recursive_directory_iterator(dir)) {
      const std::string ext = entry.path().extension().string();
      if (ext != ".jpg" && ext != ".png" && ext != ".ppm" && ext != ".pgm") continue;
      if (photos >= 40) break;  // a sample: each image costs two detections per refinement
      const cv::Mat gray = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
      if (gray.empty()) continue;
      CAPTURE(entry.path().string());
      found += check_same(gray, dictionary, cv::aruco::CORNER_REFINE_NONE);
      found += check_same(gray, dictionary, cv::aruco::CORNER_REFINE_SUBPIX);
      ++photos;
    }
  }
  MESSAGE(photos, " photos, markers both found with two refinements: ", found);
  CHECK(photos > 0);
  CHECK(found >= 12);  // the tutorial photo's markers, twice, at least
}

TEST_CASE("ArucoSearch refuses the parameters it does not follow detectMarkers in") {
  auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250);
  for (int refinement : {cv::aruco::CORNER_REFINE_CONTOUR, cv::aruco::CORNER_REFINE_APRILTAG}) {
    auto params = cv::aruco::DetectorParameters::create();
    params->cornerRefinementMethod = refinement;
    CHECK_THROWS_WITH_AS(ArucoSearch(dict, params), doctest::Contains("subpix"), mxr::Error);
  }
  auto inverted = cv::aruco::DetectorParameters::create();
  inverted->detectInvertedMarker = true;
  CHECK_THROWS_AS(ArucoSearch(dict, inverted), mxr::Error);
}
