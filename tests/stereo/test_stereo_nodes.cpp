// The stereo nodes through NodeRunner: load-time param errors, bad input, the OpenCV
// matchers beside mxr's, rig files, calibration (synthetic and real), rectify, depth.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/register_all.hpp"
#include "nodes/stereo/block_match.hpp"
#include "nodes/stereo/calibrate.hpp"
#include "nodes/stereo/depth.hpp"
#include "nodes/stereo/rig_io.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"
#include "tests/stereo/chessboard.hpp"
#include "tests/stereo/synthetic.hpp"

namespace {

const mxr::Registry& registry() {
  static const mxr::Registry r = [] {
    mxr::Registry reg;
    mxr::register_vision_types(reg.port_types());
    mxr::register_stereo_nodes(reg);
    return reg;
  }();
  return r;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const mxr::Error& e) {
    return e.what();
  }
  return "";
}

cv::Mat bgr(const cv::Mat& grey) {
  cv::Mat out;
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat interior(cv::Size size, int x0, int margin) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  m(cv::Rect(x0 + margin, margin, size.width - x0 - 2 * margin, size.height - 2 * margin)).setTo(255);
  return m;
}

// A calibrated-looking rig: f = 500, baseline 0.1 m, no distortion, 320x240.
mxr::Rig simple_rig() {
  mxr::Rig rig;
  rig.image_size = {320, 240};
  rig.K1 = (cv::Mat_<double>(3, 3) << 500, 0, 160, 0, 500, 120, 0, 0, 1);
  rig.K2 = rig.K1.clone();
  rig.D1 = cv::Mat::zeros(1, 5, CV_64F);
  rig.D2 = rig.D1.clone();
  rig.R = cv::Mat::eye(3, 3, CV_64F);
  rig.T = (cv::Mat_<double>(3, 1) << -0.1, 0, 0);
  cv::stereoRectify(rig.K1, rig.D1, rig.K2, rig.D2, rig.image_size, rig.R, rig.T, rig.R1, rig.R2,
                    rig.P1, rig.P2, rig.Q, cv::CALIB_ZERO_DISPARITY, 0);
  rig.E = cv::Mat::eye(3, 3, CV_64F);
  rig.F = cv::Mat::eye(3, 3, CV_64F);
  mxr::stereo::build_rectify_maps(rig);
  return rig;
}

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "mxr_test_stereo";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

}  // namespace

TEST_CASE("stereo matchers: bad params are load-time errors naming the param") {
  for (const char* type : {"stereo.block_match", "stereo.opencv_bm", "stereo.opencv_sgbm"}) {
    CAPTURE(type);
    CHECK(error_of([&] { mxr::NodeRunner(registry(), type, {{"num_disparities", 60}}); })
              .find("multiple of 16 (got 60)") != std::string::npos);
    CHECK(error_of([&] { mxr::NodeRunner(registry(), type, {{"block_size", 8}}); }).find("odd") !=
          std::string::npos);
    CHECK(error_of([&] { mxr::NodeRunner(registry(), type, {{"no_such_param", 1}}); }) != "");
  }
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.opencv_bm", {{"prefilter", "none"}}); }) != "");
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.sgm", {{"num_disparities", 60}}); })
            .find("multiple of 16 (got 60)") != std::string::npos);
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.sgm", {{"paths", 6}}); })
            .find("must be 4 or 8 (got 6)") != std::string::npos);
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.sgm", {{"p1", 20}, {"p2", 10}}); }) ==
        "stereo.sgm: /params/p2: must be larger than p1 (got 10, p1 is 20)");
}

TEST_CASE("stereo matchers: different sizes and non-8-bit input are errors, not crashes") {
  for (const char* type : {"stereo.block_match", "stereo.sgm", "stereo.opencv_bm", "stereo.opencv_sgbm"}) {
    CAPTURE(type);
    {
      mxr::NodeRunner r(registry(), type);
      r.push("left", cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(9)), 0);
      r.push("right", cv::Mat(240, 300, CV_8UC3, cv::Scalar::all(9)), 0);
      CHECK(error_of([&] { r.run(); }).find("320x240 but right is 300x240") != std::string::npos);
    }
    {
      mxr::NodeRunner r(registry(), type);
      r.push("left", cv::Mat(240, 320, CV_16UC1, cv::Scalar::all(9)), 0);
      r.push("right", cv::Mat(240, 320, CV_16UC1, cv::Scalar::all(9)), 0);
      CHECK(error_of([&] { r.run(); }).find("8-bit") != std::string::npos);
    }
  }
}

TEST_CASE("stereo matchers: all four recover fronto-parallel planes, and mxr's node equals its algorithm") {
  const auto scene = mxr::test::planes_with_patch({320, 240}, 9, 27, {150, 60, 90, 100});
  cv::Mat where = interior(scene.left.size(), 47, 8);
  cv::Mat edges = cv::Mat::zeros(where.size(), CV_8UC1);
  cv::rectangle(edges, cv::Rect(150, 60, 90, 100), cv::Scalar(255), 15);
  where.setTo(0, edges);
  cv::Mat occ;
  cv::dilate(scene.occluded, occ, cv::Mat::ones(1, 15, CV_8UC1));
  where.setTo(0, occ);
  for (const char* type : {"stereo.block_match", "stereo.sgm", "stereo.opencv_bm", "stereo.opencv_sgbm"}) {
    CAPTURE(type);
    mxr::json params{{"num_disparities", 48}};
    if (std::string(type) != "stereo.sgm") params["block_size"] = 9;
    mxr::NodeRunner r(registry(), type, params);
    r.push("left", bgr(scene.left), 3);
    r.push("right", bgr(scene.right), 3);
    r.run();
    REQUIRE(r.outputs("disparity").size() == 1);
    CHECK(r.outputs("disparity")[0].seq() == 3);
    const cv::Mat& d = r.output<cv::Mat>("disparity", 0);
    CHECK(d.type() == CV_32FC1);
    CHECK(mxr::test::agreement(d, scene.disparity, where, 1.0).within >= 0.98);
  }
  mxr::NodeRunner r(registry(), "stereo.block_match", {{"num_disparities", 48}, {"threads", 2}});
  r.push("left", bgr(scene.left), 0);
  r.push("right", bgr(scene.right), 0);
  r.push("left", scene.left, 1);
  r.push("right", scene.right, 1);
  r.run();
  mxr::stereo::BlockMatchParams p;
  p.num_disparities = 48;
  cv::Mat expected;
  mxr::stereo::BlockMatcher(p).compute(scene.left, scene.right, expected);
  for (int i = 0; i < 2; ++i) {
    const cv::Mat& d = r.output<cv::Mat>("disparity", i);
    cv::Mat a = d.clone(), b = expected.clone();
    cv::patchNaNs(a, -1);
    cv::patchNaNs(b, -1);
    CHECK(cv::norm(a, b, cv::NORM_INF) == 0);
  }
  // Two frames in flight: the second did not overwrite the first packet's pixels.
  CHECK(r.output<cv::Mat>("disparity", 0).data != r.output<cv::Mat>("disparity", 1).data);
}

TEST_CASE("rig files: YAML and XML round trip, and missing, corrupt and incomplete files are clear errors") {
  const mxr::Rig rig = simple_rig();
  for (const char* ext : {".yml", ".xml"}) {
    const std::string path = temp_path(std::string("rig") + ext);
    mxr::stereo::save_rig(path, rig);
    const mxr::Rig back = mxr::stereo::load_rig(path);
    CHECK(back.image_size == rig.image_size);
    CHECK(cv::norm(back.K1, rig.K1) == 0);
    CHECK(cv::norm(back.T, rig.T) == 0);
    CHECK(cv::norm(back.Q, rig.Q) == 0);
    CHECK(cv::norm(back.P2, rig.P2) == 0);
    CHECK(!back.map1x.empty());
    CHECK(back.baseline() == doctest::Approx(0.1));
  }
  CHECK(error_of([] { mxr::stereo::load_rig(temp_path("absent.yml")); }).find("does not exist") !=
        std::string::npos);
  const std::string corrupt = temp_path("corrupt.yml");
  std::ofstream(corrupt) << "%YAML:1.0\nK1: [1, 2\n  : {{{\n";
  CHECK(error_of([&] { mxr::stereo::load_rig(corrupt); }).find("corrupt.yml") != std::string::npos);
  const std::string partial = temp_path("partial.yml");
  std::ofstream(partial) << "%YAML:1.0\n---\nimage_width: 320\nimage_height: 240\n";
  CHECK(error_of([&] { mxr::stereo::load_rig(partial); }).find("has no matrix K1") != std::string::npos);
  // stereo.rectify fails at open, naming the file.
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.rectify", {{"rig", "no/such/rig.yml"}}); })
            .find("no/such/rig.yml") != std::string::npos);
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.rectify"); }) != "");  // rig is required
}

TEST_CASE("hostile rig files are errors naming the file and the key, before OpenCV allocates") {
  // The error for a file holding `text`, after the "rig file 'PATH'" that every one starts with.
  auto error_for = [](const std::string& name, const std::string& text) {
    const std::string path = temp_path(name);
    std::ofstream(path) << text;
    const std::string error = error_of([&] { mxr::stereo::read_rig(path); });
    const std::string file = "rig file '" + path + "'";
    return error.rfind(file, 0) == 0 ? error.substr(file.size()) : "does not name the file: " + error;
  };
  const std::string size = "%YAML:1.0\n---\nimage_width: 64\nimage_height: 48\n";
  // `fs["K1"] >> mat` allocated the 100000 x 100000 doubles the file claimed.
  CHECK(error_for("huge.yml", size + "K1: !!opencv-matrix\n   rows: 100000\n   cols: 100000\n   dt: d\n   data: [ 1. ]\n") ==
        ": K1 is 100000x100000, more than 16 a side or empty");
  CHECK(error_for("short.yml", size + "K1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 2. ]\n") ==
        ": K1 holds 2 values for 3x3");
  CHECK(error_for("nan.yml", size + "K1: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: d\n   data: [ .nan ]\n") ==
        ": K1 element 0 is not a finite number");
  CHECK(error_for("big.yml", "%YAML:1.0\n---\nimage_width: 1000000\nimage_height: 48\n") ==
        " has image size 1000000x48, expected whole pixels in [1, 16384]");
  CHECK(error_for("text.yml", "%YAML:1.0\n---\nimage_width: wide\nimage_height: 48\n") ==
        " has no image_width / image_height numbers");
  // OpenCV's parsers never return on these, or crash: refused first (fuzz/regressions/rig/).
  const struct {
    std::string name, text, error;
  } hostile[] = {
      {"dedent.yml", "%YAML:1.0\n   s:0\n x---\n",
       " line 3: indented by 1, less than the document's first key (3): not YAML"},
      {"directives.yml", "%YAML:1.0\n%TAG ! x\n   s:0\n x---\n",
       " line 4: indented by 1, less than the document's first key (3): not YAML"},
      {"dashes.yml", "%YAML:1.0\n----width4\ni: -48\n", " line 2: \"---\" runs on into \"----width4\": not YAML"},
      {"ended.yml", "%YAML:1.0\n   a: 1\n   ...\n   - x\n",
       " line 4: after \"...\" a document must start with \"---\": not YAML"},
      {"end_runs_on.yml", "%YAML:1.0\na: 1\n...-\n", " line 3: \"...\" runs on into other text: not YAML"},
      {"unended.yml", "%YAML:1.0\n--- - a\n--- -- b\n",
       " line 3: a document must end with \"...\" before \"---\" starts the next: not YAML"},
      {"nul.xml", std::string("<?xml n=\0\"q\"", 13), " holds a NUL byte at offset 8: not a text file"},
      {"rig.yml.gz", std::string("\x1f\x8b\x08\0", 4), " is gzip-compressed: mxr reads these files as text, gunzip it first"},
      {"cut.xml", "<?xml version=\"1.0\"?>\n<opencv_storage>\n<K1 a = \n",
       " ends inside a tag, at an attribute's '=' with no value: not XML"},
  };
  for (const auto& h : hostile) {
    CAPTURE(h.name);
    CHECK(error_for(h.name, h.text) == h.error);
  }
  // What OpenCV writes between documents passes the guard.
  CHECK(error_for("two.yml", size + "...\n---\nimage_width: 64\n") == " has no matrix K1");
}

TEST_CASE("stereo.depth: Z = f B / d through Q, NaN where no disparity") {
  const mxr::Rig rig = simple_rig();
  cv::Mat d(240, 320, CV_32FC1, cv::Scalar(10));
  d.at<float>(5, 7) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(6, 7) = 0;
  mxr::NodeRunner r(registry(), "stereo.depth", {{"points", true}}, {"rig"});
  r.push("rig", rig, 0);
  r.push("disparity", d, 0);
  r.run();
  const cv::Mat& z = r.output<cv::Mat>("depth", 0);
  CHECK(z.at<float>(100, 100) == doctest::Approx(500 * 0.1 / 10).epsilon(1e-6));
  CHECK(std::isnan(z.at<float>(5, 7)));
  CHECK(std::isnan(z.at<float>(6, 7)));
  const cv::Mat& pts = r.output<cv::Mat>("points", 0);
  // Pixel (260, 120): 100 px right of the principal point at Z = 5 m -> X = 1 m.
  const cv::Vec3f p = pts.at<cv::Vec3f>(120, 260);
  CHECK(p[0] == doctest::Approx(1.0).epsilon(1e-5));
  CHECK(p[1] == doctest::Approx(0.0));
  CHECK(p[2] == doctest::Approx(5.0).epsilon(1e-6));
  mxr::NodeRunner wrong(registry(), "stereo.depth", mxr::json::object(), {"rig"});
  wrong.push("rig", rig, 0);
  wrong.push("disparity", cv::Mat(100, 100, CV_32FC1, cv::Scalar(1)), 0);
  CHECK(error_of([&] { wrong.run(); }).find("rig is for 320x240") != std::string::npos);

  // Without a rig: the camera params and a baseline give the same depth and points.
  const cv::Mat P1 = rig.P1;
  mxr::NodeRunner params(registry(), "stereo.depth",
                         {{"points", true}, {"fx", P1.at<double>(0, 0)}, {"cx", P1.at<double>(0, 2)},
                          {"cy", P1.at<double>(1, 2)}, {"baseline", rig.baseline()}});
  params.push("disparity", d, 0);
  params.run();
  CHECK(params.output<cv::Mat>("depth", 0).at<float>(100, 100) == doctest::Approx(z.at<float>(100, 100)));
  const cv::Vec3f q = params.output<cv::Mat>("points", 0).at<cv::Vec3f>(120, 260);
  for (int i = 0; i < 3; ++i) CHECK(q[i] == doctest::Approx(p[i]));
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.depth"); }).find("no intrinsics") != std::string::npos);
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.depth", {{"fx", 500.0}}); }).find("baseline") !=
        std::string::npos);
}

TEST_CASE("stereo.colorize: colour map from min to max, NaN black") {
  cv::Mat d(10, 20, CV_32FC1);
  for (int x = 0; x < 20; ++x) d.col(x).setTo(x);
  d.at<float>(3, 3) = std::numeric_limits<float>::quiet_NaN();
  mxr::NodeRunner r(registry(), "stereo.colorize", {{"max_disparity", 19.0}});
  r.push("disparity", d, 0);
  r.run();
  const cv::Mat& img = r.output<cv::Mat>("image", 0);
  CHECK(img.type() == CV_8UC3);
  CHECK(img.at<cv::Vec3b>(3, 3) == cv::Vec3b(0, 0, 0));
  cv::Mat lo(1, 1, CV_8UC1, cv::Scalar(0)), hi(1, 1, CV_8UC1, cv::Scalar(255)), clo, chi;
  cv::applyColorMap(lo, clo, cv::COLORMAP_JET);
  cv::applyColorMap(hi, chi, cv::COLORMAP_JET);
  CHECK(img.at<cv::Vec3b>(0, 0) == clo.at<cv::Vec3b>(0, 0));
  CHECK(img.at<cv::Vec3b>(0, 19) == chi.at<cv::Vec3b>(0, 0));
}

TEST_CASE("stereo.calibrate + stereo.rectify: synthetic views recover focal length and baseline within 1%") {
  const cv::Size image(640, 480), inner(9, 6);
  const double square = 0.03;
  mxr::test::Camera c1{{500, 0, 320, 0, 500, 240, 0, 0, 1},
                       (cv::Mat_<double>(1, 5) << -0.12, 0.03, 0, 0, 0),
                       cv::Matx33d::eye(),
                       {0, 0, 0}};
  cv::Mat rot;
  cv::Rodrigues(cv::Vec3d(0.004, -0.02, 0.003), rot);
  mxr::test::Camera c2{{510, 0, 316, 0, 510, 244, 0, 0, 1},
                       (cv::Mat_<double>(1, 5) << -0.09, 0.02, 0, 0, 0),
                       cv::Matx33d(rot),
                       {-0.08, 0.001, 0.0005}};
  const cv::Vec3d tilts[] = {{0, 0, 0},        {0.35, 0, 0},     {-0.35, 0.1, 0},  {0, 0.4, 0.1},
                             {0.1, -0.4, -0.1}, {0.25, 0.25, 0.2}, {-0.2, -0.3, 0.3}, {0.3, -0.2, -0.25}};
  const double depths[] = {0.55, 0.6, 0.5, 0.65, 0.5, 0.6, 0.55, 0.5};
  const cv::Vec2d offsets[] = {{0, 0},     {-0.07, -0.04}, {0.07, 0.04}, {-0.07, 0.05},
                               {0.07, -0.05}, {0, 0.06},    {0, -0.06},   {0.05, 0}};
  const std::string out = temp_path("synthetic_rig.yml");
  mxr::NodeRunner cal(registry(), "stereo.calibrate",
                      {{"board", {9, 6}}, {"square", square}, {"path", out}, {"min_views", 6}});
  std::vector<cv::Mat> lefts, rights;
  for (int v = 0; v < 8; ++v) {
    cv::Mat rb;
    cv::Rodrigues(tilts[v], rb);
    const cv::Matx33d R(rb);
    // Board centre ahead of the midpoint between the cameras, moved about the view.
    const cv::Vec3d centre(4 * square, 2.5 * square, 0);
    const cv::Vec3d t = cv::Vec3d(-0.04 + offsets[v][0], offsets[v][1], depths[v]) - R * centre;
    lefts.push_back(mxr::test::render_chessboard(c1, R, t, inner, square, image));
    rights.push_back(mxr::test::render_chessboard(c2, R, t, inner, square, image));
    cal.push("left", lefts.back(), v);
    cal.push("right", rights.back(), v);
  }
  cal.run();
  cal.close();
  const mxr::Rig& rig = cal.output<mxr::Rig>("rig", 0);
  CHECK(rig.K1.at<double>(0, 0) == doctest::Approx(500).epsilon(0.01));
  CHECK(rig.K2.at<double>(0, 0) == doctest::Approx(510).epsilon(0.01));
  CHECK(cv::norm(rig.T) == doctest::Approx(cv::norm(c2.T)).epsilon(0.01));
  CHECK(rig.rms < 0.2);
  // The file is the rig; stereo.rectify aligns the board's rows in both views.
  mxr::NodeRunner rect(registry(), "stereo.rectify", {{"rig", out}});
  rect.push("left", bgr(lefts[0]), 0);
  rect.push("right", bgr(rights[0]), 0);
  rect.run();
  std::vector<cv::Point2f> cl, cr;
  cv::Mat gl, gr;
  cv::cvtColor(rect.output<cv::Mat>("left", 0), gl, cv::COLOR_BGR2GRAY);
  cv::cvtColor(rect.output<cv::Mat>("right", 0), gr, cv::COLOR_BGR2GRAY);
  REQUIRE(mxr::stereo::find_chessboard(gl, inner, cl));
  REQUIRE(mxr::stereo::find_chessboard(gr, inner, cr));
  double mean = 0, worst = 0;
  for (std::size_t i = 0; i < cl.size(); ++i) {
    mean += std::abs(cl[i].y - cr[i].y) / cl.size();
    worst = std::max(worst, double(std::abs(cl[i].y - cr[i].y)));
  }
  MESSAGE("corners found again in the rectified pair: |y_l - y_r| mean " << mean << " max " << worst);
  CHECK(mean < 0.5);
  // The calibration's own corners, rectified through the rig.
  mxr::stereo::ChessboardViews views;
  for (int v = 0; v < 8; ++v) mxr::stereo::add_view(views, lefts[v], rights[v], inner, v);
  double rows_mean, rows_max;
  mxr::stereo::row_alignment(rig, views, rows_mean, rows_max);
  MESSAGE("calibration corners rectified: |y_l - y_r| mean " << rows_mean << " max " << rows_max);
  CHECK(rows_mean < 0.5);
  CHECK(rect.output<mxr::Rig>("rig", 0).baseline() == doctest::Approx(0.08).epsilon(0.01));
}

TEST_CASE("stereo.calibrate: too few views is an error at end of stream") {
  mxr::NodeRunner cal(registry(), "stereo.calibrate", {{"min_views", 3}});
  cv::Mat blank(480, 640, CV_8UC3, cv::Scalar::all(128));
  cal.push("left", blank, 0);
  cal.push("right", blank, 0);
  cal.run();
  CHECK(error_of([&] { cal.close(); }).find("both views of 0 of 1 pairs") != std::string::npos);
  CHECK(error_of([] { mxr::NodeRunner(registry(), "stereo.calibrate", {{"board", {9}}}); }) != "");
}

TEST_CASE("stereo.calibrate on the real chessboard set: RMS < 0.5 px, rows aligned within 0.5 px") {
  const std::string dir = "../shared/data/stereo_calib_chessboard/";
  if (!std::filesystem::exists(dir + "left01.jpg")) {
    MESSAGE("skipped: " << dir << " is absent");
    return;
  }
  mxr::stereo::ChessboardViews views;
  int seq = 0;
  for (const char* id : {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12"}) {
    const cv::Mat l = cv::imread(dir + "left" + id + ".jpg", cv::IMREAD_GRAYSCALE);
    const cv::Mat r = cv::imread(dir + "right" + id + ".jpg", cv::IMREAD_GRAYSCALE);
    REQUIRE(!l.empty());
    mxr::stereo::add_view(views, l, r, {9, 6}, seq++);
  }
  const auto c = mxr::stereo::calibrate_stereo(views, {});
  MESSAGE("views " << c.views.left.size() << "/" << views.offered << " (dropped " << c.dropped.size()
                   << "), RMS " << c.rig.rms
                   << " px, rows mean " << c.row_error_mean << " max " << c.row_error_max
                   << " px, f " << c.rig.K1.at<double>(0, 0));
  CHECK(views.left.size() == 11);
  CHECK(c.views.left.size() == 11);
  CHECK(c.rig.rms < 0.5);
  CHECK(c.row_error_mean < 0.5);
  // The worst of 594 corners: corner noise of ~0.2 px per image puts it near 3 sigma.
  CHECK(c.row_error_max < 1.0);
  // OpenCV's own prior calibration of the left camera (left_intrinsics.yml, not truth).
  CHECK(c.rig.K1.at<double>(0, 0) == doctest::Approx(535.9157).epsilon(0.01));
}
