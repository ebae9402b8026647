// calib.marker_depth: the least-squares fit of Z = K1 / x + K2, disparity sampling, the
// Table 5.3 error figures, and the thesis's 5.2.3 experiment on a synthetic scene.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "nodes/calib/marker_depth.hpp"
#include "nodes/marker/pose.hpp"
#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::calib;
using namespace mxr::marker;

namespace {

mxr::Registry calib_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_marker_nodes(r);
  mxr::register_calib_nodes(r);
  return r;
}

std::string temp_file(const char* name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

mxr::json read_json(const std::string& path) {
  std::ifstream f(path);
  return mxr::json::parse(f);
}

}  // namespace

TEST_CASE("the fit recovers K1 and K2 exactly from exact pairs, in both encodings") {
  std::vector<double> d, z;
  for (double disparity : {20.0, 35.0, 50.0, 80.0}) {
    d.push_back(disparity);
    z.push_back(48.0 / disparity + 0.02);
  }
  DepthFit fit = fit_marker_depth(d, z, DisparityModel::Pixels);
  CHECK(fit.k1 == doctest::Approx(48.0).epsilon(1e-12));
  CHECK(fit.k2 == doctest::Approx(0.02).epsilon(1e-12));
  CHECK(fit.rms < 1e-12);
  CHECK(fit.pairs == 4);
  CHECK(depth_from_disparity(40, fit, DisparityModel::Pixels) == doctest::Approx(1.22));

  // Thesis encoding: 255 - d is proportional to the disparity (eq. 4.2.5).
  std::vector<double> t;
  for (double disparity : d) t.push_back(255 - disparity);
  DepthFit thesis = fit_marker_depth(t, z, DisparityModel::Thesis);
  CHECK(thesis.k1 == doctest::Approx(48.0).epsilon(1e-12));
  CHECK(thesis.k2 == doctest::Approx(0.02).epsilon(1e-12));
  CHECK(std::isnan(depth_from_disparity(255, thesis, DisparityModel::Thesis)));
}

TEST_CASE("the fit refuses too few pairs and pairs at a single disparity") {
  CHECK_THROWS_WITH_AS(fit_marker_depth({30}, {1.6}, DisparityModel::Pixels), doctest::Contains("at least 2"), mxr::Error);
  CHECK_THROWS_WITH_AS(fit_marker_depth({30, 30, 30}, {1.6, 1.61, 1.59}, DisparityModel::Pixels),
                       doctest::Contains("different disparities"), mxr::Error);
  CHECK_THROWS_WITH_AS(fit_marker_depth({30, 0}, {1.6, 1.0}, DisparityModel::Pixels), doctest::Contains("not valid"),
                       mxr::Error);
}

TEST_CASE("disparity is the median of the valid values in the window, clipped at the border") {
  cv::Mat disp(10, 10, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  disp.at<float>(5, 5) = 10;
  disp.at<float>(4, 5) = 12;
  disp.at<float>(6, 6) = 40;  // an outlier the median ignores
  CHECK(*sample_disparity(disp, cv::Point2f(5.2f, 4.9f), 3, DisparityModel::Pixels) == doctest::Approx(12));
  disp.at<float>(5, 4) = 11;
  CHECK(*sample_disparity(disp, cv::Point2f(5, 5), 3, DisparityModel::Pixels) == doctest::Approx(11.5));
  CHECK_FALSE(sample_disparity(disp, cv::Point2f(0, 9), 3, DisparityModel::Pixels));
  disp.at<float>(9, 0) = 7;
  CHECK(*sample_disparity(disp, cv::Point2f(0, 9), 3, DisparityModel::Pixels) == doctest::Approx(7));
  disp.at<float>(9, 1) = 255;  // zero disparity in the thesis encoding: not valid there
  CHECK(*sample_disparity(disp, cv::Point2f(0, 9), 3, DisparityModel::Thesis) == doctest::Approx(7));
}

TEST_CASE("Table 5.3 figures: deviation about the reference and mean relative error") {
  DepthError e = depth_error({1.01, 0.99, 2.04}, {1.0, 1.0, 2.0});
  CHECK(e.n == 3);
  CHECK(e.sigma_mm == doctest::Approx(std::sqrt((1e-4 + 1e-4 + 16e-4) / 3) * 1000));
  CHECK(e.average_error_pct == doctest::Approx((1.0 + 1.0 + 2.0) / 3));
}

TEST_CASE("calib.marker_depth: bad params are load errors") {
  mxr::Registry registry = calib_registry();
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "calib.marker_depth"), doctest::Contains("path"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "calib.marker_depth", {{"path", "x.json"}, {"window", 4}}),
                       doctest::Contains("odd"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry, "calib.marker_depth", {{"path", "x.json"}, {"model", "linear"}}),
                       doctest::Contains("thesis"), mxr::Error);
}

TEST_CASE("thesis 5.2.3 on a synthetic scene: marker moved 0.5 m to 1.5 m in 100 mm steps") {
  // A head-on 16 cm tag36h11 tag (small placement tilts), f = 800 px, rendered with blur and
  // noise and found by marker.apriltag; a disparity map from a 6 cm stereo rig, d = fB / Z,
  // with 0.25 px noise and StereoBM's 1/16 px steps; the truth is the reference.
  mxr::Registry registry = calib_registry();
  const double f = 800, baseline = 0.06;
  mxr::CameraModel cam = mxr::pinhole_camera(f, f, 319.5, 239.5);
  mxr::NodeRunner tags(registry, "marker.apriltag",
                       {{"refine_edges", true}, {"tag_size", 0.16}, {"fx", f}, {"fy", f}, {"cx", 319.5}, {"cy", 239.5}});
  std::string out = temp_file("mxr_marker_depth.json");
  mxr::NodeRunner fit(registry, "calib.marker_depth", {{"path", out}});
  cv::RNG rng(11);
  int seq = 0;
  for (double z = 0.5; z < 1.5 + 1e-9; z += 0.1, ++seq) {
    cv::Mat image(480, 640, CV_8UC1, cv::Scalar(128));
    cv::Matx33d r = synth::rotation_deg(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-5.0, 5.0));
    cv::Vec3d t(rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), z);
    synth::draw(image, synth::apriltag(0, 0.16, r, t), cam);
    synth::degrade(image, 0.8, 2.0, static_cast<std::uint64_t>(seq));
    tags.push("image", mxr::Packet::make<cv::Mat>(image, seq, seq));

    cv::Mat disp(480, 640, CV_32FC1);
    rng.fill(disp, cv::RNG::NORMAL, f * baseline / z, 0.25);
    for (int y = 0; y < disp.rows; ++y)
      for (float& v : cv::Mat_<float>(disp.row(y))) v = std::round(v * 16) / 16;
    fit.push("disparity", mxr::Packet::make<cv::Mat>(disp, seq, seq));
    fit.push("reference", mxr::Packet::make<double>(z, seq, seq));
  }
  tags.run();
  REQUIRE(tags.outputs("markers").size() == 11);
  for (std::size_t i = 0; i < 11; ++i) fit.push("markers", tags.outputs("markers")[i]);
  fit.run();
  fit.close();

  mxr::json report = read_json(out);
  std::filesystem::remove(out);
  CHECK(report["pairs"] == 11);
  CHECK(report["K1"].get<double>() == doctest::Approx(f * baseline).epsilon(0.02));
  CHECK(std::abs(report["K2"].get<double>()) < 0.01);
  const mxr::json& table = report["table_5_3"];
  double marker_sigma = table["marker_tracker"]["sigma_mm"], marker_pct = table["marker_tracker"]["average_error_pct"];
  double disp_sigma = table["disparity_map"]["sigma_mm"], disp_pct = table["disparity_map"]["average_error_pct"];
  // Beat the thesis's marker tracker (ALVAR): 7.718 mm, 0.583 %.
  CHECK(marker_sigma < 7.718);
  CHECK(marker_pct < 0.583);
  CHECK(table["marker_tracker"]["pairs"] == 11);
  MESSAGE("Table 5.3 on the synthetic scene (mxr vs thesis): marker tracker sigma " << marker_sigma
          << " mm (7.718), average error " << marker_pct << " % (0.583); disparity map sigma " << disp_sigma
          << " mm (18.627), average error " << disp_pct << " % (1.847); K1 " << report["K1"].get<double>()
          << " (fB = " << f * baseline << "), K2 " << report["K2"].get<double>() << " m");
}

TEST_CASE("calib.marker_depth: frames without a posed marker or valid disparity add no pair") {
  mxr::Registry registry = calib_registry();
  std::string out = temp_file("mxr_marker_depth_skip.json");
  mxr::NodeRunner fit(registry, "calib.marker_depth", {{"path", out}, {"marker_id", 4}});
  auto marker = [](int id, double z) {
    mxr::Marker m;
    m.id = id;
    m.has_pose = true;
    m.translation = cv::Vec3d(0, 0, z);
    m.centre = cv::Point2f(2, 2);
    return m;
  };
  cv::Mat nan(5, 5, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  fit.push("markers", mxr::Packet::make<mxr::Markers>({marker(4, 1.0)}, 1, 1));
  fit.push("disparity", mxr::Packet::make<cv::Mat>(cv::Mat(5, 5, CV_32FC1, cv::Scalar(48)), 1, 1));
  fit.push("markers", mxr::Packet::make<mxr::Markers>({marker(3, 2.0)}, 2, 2));  // other id
  fit.push("disparity", mxr::Packet::make<cv::Mat>(cv::Mat(5, 5, CV_32FC1, cv::Scalar(24)), 2, 2));
  fit.push("markers", mxr::Packet::make<mxr::Markers>({marker(4, 2.0)}, 3, 3));
  fit.push("disparity", mxr::Packet::make<cv::Mat>(nan, 3, 3));  // nothing matched
  fit.push("markers", mxr::Packet::make<mxr::Markers>({marker(4, 0.5)}, 4, 4));
  fit.push("disparity", mxr::Packet::make<cv::Mat>(cv::Mat(5, 5, CV_32FC1, cv::Scalar(96)), 4, 4));
  fit.run();
  CHECK(fit.fired() == 4);
  fit.close();
  mxr::json report = read_json(out);
  std::filesystem::remove(out);
  CHECK(report["pairs"] == 2);
  CHECK(report["K1"].get<double>() == doctest::Approx(48));
  CHECK(report.find("table_5_3") == report.end());  // no reference given
}
