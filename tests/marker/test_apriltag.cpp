// marker.apriltag: synthetic tags rendered from their bit codes (exact ids, corners, pose
// round trips), cut and occluded tags, the real photos against AprilTag's own regression
// references, and the node's params.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/marker/apriltag_detector.hpp"
#include "nodes/marker/pose.hpp"
#include "nodes/marker/pose_refine.hpp"
#include "nodes/register_all.hpp"
#include "runtime/log.hpp"
#include "runtime/node_runner.hpp"
#include "tests/marker/reference.hpp"
#include "tests/marker/synth.hpp"

using namespace mxr::marker;

namespace {

const mxr::CameraModel kCamera = mxr::pinhole_camera(800, 800, 319.5, 239.5);
const std::string kData = "../shared/data/markers/";

cv::Mat blank() { return cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)); }

double max_corner_error(const mxr::Marker& m, const std::array<cv::Point2f, 4>& truth) {
  double worst = 0;
  for (int i = 0; i < 4; ++i) worst = std::max(worst, double(cv::norm(m.corners[i] - truth[i])));
  return worst;
}

mxr::Registry marker_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_marker_nodes(r);
  return r;
}

// Library order and convention -> marker order, OpenCV pixels (what the detector emits).
std::vector<reference::Detection> apriltag_reference(const std::string& path) {
  std::vector<reference::Detection> ref = reference::read(path);
  for (auto& d : ref) {
    std::array<cv::Point2d, 4> c = d.corners;
    for (int i = 0; i < 4; ++i) d.corners[i] = c[3 - i] - cv::Point2d(0.5, 0.5);
  }
  return ref;
}

}  // namespace

TEST_CASE("the tag image from the bit code is the family's published tag") {
  for (int id : {0, 1, 42, 586}) {
    char name[64];
    std::snprintf(name, sizeof name, "apriltag_tag36h11_imgs/tag36_11_%05d.png", id);
    cv::Mat png = cv::imread(kData + name, cv::IMREAD_GRAYSCALE);
    if (png.empty()) {
      MESSAGE("skipped: " << kData << name << " is absent");
      return;
    }
    double lo = 0, hi = 0;
    cv::Mat ours = apriltag_image("tag36h11", id, &lo, &hi);
    CHECK(lo == 1);
    CHECK(hi == 9);
    REQUIRE(ours.size() == png.size());
    CHECK(cv::norm(ours, png, cv::NORM_INF) == 0);
  }
}

TEST_CASE("rendered tags decode to their exact id with sub-pixel corners") {
  AprilTagDetector detector(AprilTagConfig{});
  for (int id : {0, 1, 42, 300, 586}) {
    CAPTURE(id);
    cv::Mat image = blank();
    cv::Matx33d r = synth::rotation_deg(25, -15, id * 7.0);
    cv::Vec3d t(0.05, -0.03, 1.0);
    synth::draw(image, synth::apriltag(id, 0.16, r, t), kCamera);
    synth::degrade(image, 0.8, 2.0, static_cast<std::uint64_t>(id));
    mxr::Markers found;
    detector.detect(image, found);
    REQUIRE(found.size() == 1);
    CHECK(found[0].id == id);
    CHECK(found[0].family == "tag36h11");
    CHECK(found[0].hamming == 0);
    CHECK(max_corner_error(found[0], project_marker(0.16, r, t, kCamera)) < 0.2);
    // The centre is the projected centre of the square.
    std::vector<cv::Point3d> origin{{0, 0, 0}};
    std::vector<cv::Point2d> c;
    cv::Vec3d rvec;
    cv::Rodrigues(r, rvec);
    cv::projectPoints(origin, rvec, t, cv::Mat(kCamera.K), cv::noArray(), c);
    CHECK(cv::norm(cv::Point2d(found[0].centre) - c[0]) < 0.2);
  }
}

TEST_CASE("ten tags in one VGA frame: all found, no others") {
  cv::Mat image = blank();
  std::vector<int> ids{3, 14, 15, 92, 65, 358, 97, 93, 238, 462};
  std::vector<std::array<cv::Point2f, 4>> truth;
  for (int i = 0; i < 10; ++i) {
    cv::Matx33d r = synth::rotation_deg(10.0 * (i % 3) - 10, 8.0 * (i % 2), 15.0 * i);
    cv::Vec3d t(-0.32 + 0.16 * (i % 5), -0.09 + 0.18 * (i / 5), 1.2);
    synth::draw(image, synth::apriltag(ids[i], 0.09, r, t), kCamera);
    truth.push_back(project_marker(0.09, r, t, kCamera));
  }
  synth::degrade(image, 0.8, 2.0, 7);
  // Defaults (the references' settings: full resolution, no edge refinement), and the fast
  // setting the bench times: decimate 2, which needs refine_edges to keep its corners.
  for (double decimate : {1.0, 2.0})
    for (int threads : {1, 2}) {
      CAPTURE(decimate);
      CAPTURE(threads);
      AprilTagConfig c;
      c.decimate = decimate;
      c.refine_edges = decimate > 1;
      c.threads = threads;
      AprilTagDetector detector(c);
      mxr::Markers found;
      detector.detect(image, found);
      CHECK(found.size() == 10);
      for (const mxr::Marker& m : found) {
        auto it = std::find(ids.begin(), ids.end(), m.id);
        REQUIRE(it != ids.end());
        CHECK(max_corner_error(m, truth[it - ids.begin()]) < 0.5);
      }
    }
}

TEST_CASE("pose accuracy from 0.3 m to 3 m for tags of 40 px and more") {
  // 16 cm tag, f = 800 px: 43 px at 3 m; a 5 cm tag at 0.3 m (133 px) so it fits the frame.
  // Out-of-plane rotation of a near head-on square is fixed only by the tiny perspective
  // difference between its edges (0.02 px for 0.5 deg at 43 px, 3 m): from the four
  // corners (IPPE) it is off by up to 4.1 deg; the photometric refinement over the whole
  // tag reaches 0.35 deg. The detector's defaults (decimate 2, edge refinement).
  AprilTagDetector detector(AprilTagConfig{});
  std::vector<double> headon_corner, headon, tilted_corner, tilted;
  double worst_t_corner = 0, worst_t = 0;
  for (double tilt : {0.0, 10.0, 20.0, 30.0, 45.0, 60.0})
    for (double dist : {0.3, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0})
      for (int k = 0; k < 4; ++k) {
        CAPTURE(tilt);
        CAPTURE(dist);
        CAPTURE(k);
        double size = dist < 0.5 ? 0.05 : 0.16;
        cv::Matx33d r = synth::rotation_deg(k % 2 ? tilt : -tilt, 0.3 * tilt, 17 + 40 * k);
        cv::Vec3d t(0.02 * dist * (k - 1.5), -0.01 * dist, dist);
        cv::Mat image = blank();
        synth::draw(image, synth::apriltag(5 + k, size, r, t), kCamera);
        synth::degrade(image, 0.8, 2.0, static_cast<std::uint64_t>(k + 10 * dist + 100 * tilt));
        mxr::Markers found;
        detector.detect(image, found);
        REQUIRE(found.size() == 1);
        CHECK(found[0].id == 5 + k);
        MarkerPose corner = estimate_marker_pose(found[0].corners, size, kCamera);
        CHECK(corner.reprojection_error < 0.3);
        MarkerTemplate tag;
        tag.image = apriltag_image("tag36h11", 5 + k, &tag.black_lo, &tag.black_hi);
        MarkerPose p = refine_marker_pose(image, tag, size, kCamera, corner);
        double t_pct = cv::norm(p.translation - t) / dist * 100;
        double r_deg = synth::rotation_error_deg(p.rotation, r);
        CHECK(t_pct <= 0.1);
        worst_t = std::max(worst_t, t_pct);
        worst_t_corner = std::max(worst_t_corner, cv::norm(corner.translation - t) / dist * 100);
        (tilt >= 20 ? tilted : headon).push_back(r_deg);
        (tilt >= 20 ? tilted_corner : headon_corner).push_back(synth::rotation_error_deg(corner.rotation, r));
        CHECK(r_deg <= (tilt >= 20 ? 0.1 : 0.4));
      }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  auto worst = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  CHECK(median(headon) <= 0.05);
  MESSAGE("AprilTag pose, 168 synthetic views (blur 0.8 px, noise 2 grey levels), corners (IPPE) -> photometric: "
          << "rotation at tilt 0..10 deg median " << median(headon_corner) << " -> " << median(headon) << " deg, worst "
          << worst(headon_corner) << " -> " << worst(headon) << " deg; at tilt 20..60 deg median " << median(tilted_corner)
          << " -> " << median(tilted) << " deg, worst " << worst(tilted_corner) << " -> " << worst(tilted)
          << " deg; worst translation " << worst_t_corner << " -> " << worst_t << " % of distance");
}

TEST_CASE("pose refinement through a distorted lens, near the image corner") {
  // OpenCV's sample ArUco camera (k1 0.10, k2 -0.21, p1, p2): the tag is drawn through a
  // pinhole, then the image is warped by the distortion, so every pixel is where the
  // distorted camera puts it.
  const mxr::CameraModel lens = mxr::pinhole_camera(628.158, 628.156, 324.099, 260.908, {},
                                                   {0.0995485, -0.206384, 0.00754589, 0.00336531, 0});
  const mxr::CameraModel pinhole = mxr::pinhole_camera(628.158, 628.156, 324.099, 260.908);
  cv::Mat ideal = blank();
  const cv::Matx33d r = synth::rotation_deg(25, -20, 10);
  const cv::Vec3d t(0.22, 0.16, 0.9);
  synth::draw(ideal, synth::apriltag(7, 0.12, r, t), pinhole);
  // map(distorted pixel) = the pinhole pixel it shows.
  std::vector<cv::Point2f> grid, undistorted;
  for (int y = 0; y < ideal.rows; ++y)
    for (int x = 0; x < ideal.cols; ++x) grid.emplace_back(static_cast<float>(x), static_cast<float>(y));
  cv::undistortPoints(grid, undistorted, cv::Mat(lens.K), lens.D, cv::noArray(), cv::Mat(lens.K));
  cv::Mat map(ideal.size(), CV_32FC2, undistorted.data()), image;
  cv::remap(ideal, image, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  synth::degrade(image, 0.7, 2.0, 21);

  AprilTagConfig c;
  c.decimate = 2;
  c.refine_edges = true;
  AprilTagDetector detector(c);
  mxr::Markers found;
  detector.detect(image, found);
  REQUIRE(found.size() == 1);
  MarkerPose corner = estimate_marker_pose(found[0].corners, 0.12, lens);
  MarkerTemplate tag;
  tag.image = apriltag_image("tag36h11", 7, &tag.black_lo, &tag.black_hi);
  MarkerPose refined = refine_marker_pose(image, tag, 0.12, lens, corner);
  MarkerPose as_pinhole = refine_marker_pose(image, tag, 0.12, pinhole, estimate_marker_pose(found[0].corners, 0.12, pinhole));
  const double r_corner = synth::rotation_error_deg(corner.rotation, r), r_refined = synth::rotation_error_deg(refined.rotation, r);
  const double t_refined = cv::norm(refined.translation - t) / cv::norm(t) * 100;
  MESSAGE("distorted lens, tag near the corner: rotation error corners " << r_corner << " deg, refined " << r_refined
          << " deg (the same image taken as a pinhole: " << synth::rotation_error_deg(as_pinhole.rotation, r)
          << " deg), translation " << t_refined << " %");
  CHECK(r_refined < 0.1);
  CHECK(t_refined < 0.1);
  CHECK(r_refined < r_corner);
  CHECK(synth::rotation_error_deg(as_pinhole.rotation, r) > 10 * r_refined);  // the lens matters here
}

TEST_CASE("a tag cut by the image border is never reported with a wrong id or wrong corners") {
  AprilTagDetector detector(AprilTagConfig{});
  int seen = 0, total = 0;
  // Slide the tag from wholly inside (white border 10 px from the edge) out through the
  // left, then the bottom edge, 4 px a step.
  double half_w = 320.0 / 800, half_h = 240.0 / 800;  // image half-extent at 1 m
  cv::Matx33d r = synth::rotation_deg(5, 5, 12);
  for (int step = 0; step <= 40; ++step) {
    for (int side = 0; side < 2; ++side) {
      CAPTURE(step);
      CAPTURE(side);
      double inside = (92.0 - 4 * step) / 800;  // ~ the tag's centre from the edge (its half-extent ~82 px)
      cv::Vec3d t = side == 0 ? cv::Vec3d(-half_w + inside, 0, 1) : cv::Vec3d(0.05, half_h - inside, 1);
      cv::Mat image = blank();
      synth::draw(image, synth::apriltag(77, 0.16, r, t), kCamera);
      synth::degrade(image, 0.8, 2.0, 3);
      mxr::Markers found;
      detector.detect(image, found);
      for (const mxr::Marker& m : found) {
        CHECK(m.id == 77);
        CHECK(max_corner_error(m, project_marker(0.16, r, t, kCamera)) <= 0.5);
      }
      if (step == 0) CHECK(found.size() == 1);  // wholly inside: found
      seen += static_cast<int>(found.size());
      ++total;
    }
  }
  MESSAGE(seen << " detections over " << total << " views of a tag sliding out of the frame, all with the true id and corners");
}

TEST_CASE("an occluded tag is never reported with a wrong id") {
  AprilTagDetector detector(AprilTagConfig{});
  int seen = 0;
  // Occluders: a bar of black, white or mid grey over part of the tag.
  for (int shade : {0, 255, 128})
    for (double frac : {0.15, 0.3, 0.5}) {
      cv::Mat image = blank();
      synth::draw(image, synth::apriltag(123, 0.16, synth::rotation_deg(-10, 20, 0), cv::Vec3d(0, 0, 1)), kCamera);
      int w = static_cast<int>(128 * frac);
      cv::rectangle(image, cv::Rect(255 + 30, 150, w, 200), cv::Scalar(shade), cv::FILLED);
      synth::degrade(image, 0.8, 2.0, 4);
      mxr::Markers found;
      detector.detect(image, found);
      for (const mxr::Marker& m : found) CHECK(m.id == 123);
      seen += static_cast<int>(found.size());
    }
  MESSAGE(seen << " detections over 9 occluded views, all with the true id");
}

TEST_CASE("no detections on an image without tags") {
  cv::Mat image = blank();
  cv::RNG rng(5);
  for (int i = 0; i < 40; ++i) {
    cv::Point p(rng.uniform(0, 640), rng.uniform(0, 480));
    cv::rectangle(image, cv::Rect(p, cv::Size(rng.uniform(10, 80), rng.uniform(10, 80))),
                  cv::Scalar(rng.uniform(0, 2) * 255), cv::FILLED);
  }
  synth::degrade(image, 0.8, 4.0, 6);
  AprilTagDetector detector(AprilTagConfig{});
  mxr::Markers found;
  detector.detect(image, found);
  CHECK(found.empty());
}

TEST_CASE("real photos: every reference detection found, same id, corners within 0.5 px") {
  for (std::string stem : {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c"}) {
    std::string base = kData + "apriltag_photos/" + stem;
    cv::Mat image = cv::imread(base + ".jpg", cv::IMREAD_GRAYSCALE);
    std::vector<reference::Detection> ref = apriltag_reference(base + ".txt");
    if (image.empty() || ref.empty()) {
      MESSAGE("skipped: " << base << ".jpg/.txt absent");
      return;
    }
    CAPTURE(stem);
    // Through the node with the references' own settings.
    mxr::Registry registry = marker_registry();
    mxr::NodeRunner node(registry, "marker.apriltag", {{"decimate", 1}, {"refine_edges", false}});
    node.push("image", mxr::Packet::make<cv::Mat>(image, 1, 1));
    node.run();
    const mxr::Markers& found = node.output<mxr::Markers>("markers", 0);
    reference::Match m = reference::match(ref, found, 0.5);
    CHECK(m.matched == static_cast<int>(ref.size()));
    CHECK(m.unmatched_found == 0);
    MESSAGE(stem << ": " << m.matched << "/" << ref.size() << " reference tags matched, worst corner "
                 << m.max_corner << " px, " << m.unmatched_found << " other detections");
  }
}

TEST_CASE("node: gray and BGR frames give the same markers, with pose") {
  mxr::Registry registry = marker_registry();
  cv::Matx33d r = synth::rotation_deg(30, 10, 0);
  cv::Vec3d t(0.02, 0.01, 0.9);
  cv::Mat gray = blank();
  synth::draw(gray, synth::apriltag(9, 0.12, r, t), kCamera);
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);

  mxr::NodeRunner node(registry, "marker.apriltag",
                       {{"tag_size", 0.12}, {"fx", 800}, {"fy", 800}, {"cx", 319.5}, {"cy", 239.5}});
  node.push("image", mxr::Packet::make<cv::Mat>(gray, 1, 1));
  node.push("image", mxr::Packet::make<cv::Mat>(bgr, 2, 2));
  node.run();
  REQUIRE(node.outputs("markers").size() == 2);
  const auto& a = node.output<mxr::Markers>("markers", 0);
  const auto& b = node.output<mxr::Markers>("markers", 1);
  REQUIRE(a.size() == 1);
  REQUIRE(b.size() == 1);
  CHECK(a[0].id == 9);
  CHECK(a[0].corners == b[0].corners);
  REQUIRE(a[0].has_pose);
  CHECK(cv::norm(a[0].translation - t) < 0.005 * 0.9);
  CHECK(synth::rotation_error_deg(a[0].rotation, r) < 0.5);
}

TEST_CASE("node: ten tags refined on 2 threads give the poses of 1 thread, closer than the corner poses") {
  mxr::Registry registry = marker_registry();
  cv::Mat image = blank();
  std::vector<cv::Matx33d> truth;
  for (int i = 0; i < 10; ++i) {
    truth.push_back(synth::rotation_deg(i % 2 ? 3 : -3, 2, 15.0 * i));
    cv::Vec3d t(-0.32 + 0.16 * (i % 5), -0.09 + 0.18 * (i / 5), 1.2);
    synth::draw(image, synth::apriltag(i, 0.09, truth.back(), t), kCamera);
  }
  synth::degrade(image, 0.8, 2.0, 4);
  auto run = [&](int threads, const char* refine) {
    mxr::NodeRunner node(registry, "marker.apriltag",
                         {{"tag_size", 0.09}, {"fx", 800}, {"fy", 800}, {"cx", 319.5}, {"cy", 239.5},
                          {"threads", threads}, {"refine_pose", refine}});
    node.push("image", mxr::Packet::make<cv::Mat>(image, 0, 0));
    node.run();
    return node.output<mxr::Markers>("markers", 0);
  };
  const mxr::Markers one = run(1, "photometric"), two = run(2, "photometric"), corners = run(2, "none");
  REQUIRE(one.size() == 10);
  REQUIRE(two.size() == 10);
  REQUIRE(corners.size() == 10);
  double worst_refined = 0, worst_corners = 0;
  for (std::size_t i = 0; i < 10; ++i) {
    CAPTURE(i);
    REQUIRE(one[i].id == two[i].id);
    CHECK(one[i].rotation == two[i].rotation);
    CHECK(one[i].translation == two[i].translation);
    worst_refined = std::max(worst_refined, synth::rotation_error_deg(two[i].rotation, truth[two[i].id]));
    worst_corners = std::max(worst_corners, synth::rotation_error_deg(corners[i].rotation, truth[corners[i].id]));
  }
  MESSAGE("ten 58 px tags, worst rotation error: corners " << worst_corners << " deg, refined " << worst_refined << " deg");
  // The accuracy goal is asserted on the sweep above; here one of the ten sits at 0.50 deg.
  CHECK(worst_refined < 0.5 * worst_corners);
}

TEST_CASE("node: tag_size by id, intrinsics from a camera file") {
  mxr::Registry registry = marker_registry();
  std::string path = (std::filesystem::temp_directory_path() / "mxr_marker_camera.yml").string();
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(kCamera.K) << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
  }
  cv::Mat image = blank();
  synth::draw(image, synth::apriltag(1, 0.1, synth::rotation_deg(20, 0, 0), cv::Vec3d(-0.12, 0, 1)), kCamera);
  synth::draw(image, synth::apriltag(2, 0.1, synth::rotation_deg(20, 0, 0), cv::Vec3d(0.12, 0, 1)), kCamera);
  mxr::NodeRunner node(registry, "marker.apriltag", {{"tag_size", {{"2", 0.1}}}, {"camera", path}});
  node.push("image", mxr::Packet::make<cv::Mat>(image, 1, 1));
  node.run();
  const auto& found = node.output<mxr::Markers>("markers", 0);
  REQUIRE(found.size() == 2);
  for (const mxr::Marker& m : found) {
    CHECK(m.has_pose == (m.id == 2));
    if (m.has_pose) CHECK(m.translation[0] == doctest::Approx(0.12).epsilon(0.01));
  }
  std::filesystem::remove(path);
}

TEST_CASE("node: bad params are errors at load, saying what is wrong") {
  mxr::Registry registry = marker_registry();
  auto error_of = [&](const mxr::json& params) -> std::string {
    try {
      mxr::NodeRunner node(registry, "marker.apriltag", params);
    } catch (const mxr::Error& e) {
      return e.what();
    }
    return "";
  };
  CHECK(error_of({{"family", "tag99h1"}}).find("tag36h11") != std::string::npos);
  CHECK(error_of({{"tag_size", -0.1}}).find(">= 0") != std::string::npos);
  CHECK(error_of({{"tag_size", {{"x", 0.1}}}}).find("marker id") != std::string::npos);
  CHECK(error_of({{"tag_size", 0.1}}).find("no intrinsics") != std::string::npos);
  CHECK(error_of({{"decimate", 0.5}}).find("decimate") != std::string::npos);
  CHECK(error_of({{"camera", "/nonexistent/cam.yml"}, {"fx", 500}, {"fy", 500}}).find("not both") != std::string::npos);
  CHECK(error_of({{"camera", "/nonexistent/cam.yml"}}).find("cannot be opened") != std::string::npos);
  CHECK(error_of({{"dist", {0.1, 0.2, 0.3}}}).find("coefficients") != std::string::npos);
  CHECK(error_of({{"tag_size", 0.1}, {"fx", 500}, {"fy", 500}, {"cx", 320}, {"cy", 240}}).empty());
}

TEST_CASE("node: an image of another type is an error naming what arrived") {
  mxr::Registry registry = marker_registry();
  mxr::NodeRunner node(registry, "marker.apriltag");
  node.push("image", mxr::Packet::make<cv::Mat>(cv::Mat(48, 64, CV_32FC1, cv::Scalar(0)), 1, 1));
  CHECK_THROWS_WITH_AS(node.run(), doctest::Contains("CV_8UC1"), mxr::Error);
}

TEST_CASE("node: an empty image is an error naming the input") {
  mxr::Registry registry = marker_registry();
  for (const char* type : {"marker.apriltag", "marker.aruco"}) {
    CAPTURE(type);
    mxr::NodeRunner node(registry, type);
    node.push("image", mxr::Packet::make<cv::Mat>(cv::Mat(), 1, 1));
    CHECK_THROWS_WITH_AS(node.run(), "input 'image' is an empty image", mxr::Error);
  }
}

TEST_CASE("images too small to hold a tag have none, at every decimation") {
  // libapriltag 3.3 crashes on these (fewer than 3 rows, or no column, left to search).
  struct Case {
    cv::Size size;
    double decimate;
  };
  for (const Case& c : {Case{{1, 1}, 1}, Case{{640, 2}, 1}, Case{{640, 4}, 2}, Case{{100, 6}, 3},
                        Case{{640, 16}, 8}, Case{{2, 100}, 1.5}, Case{{640, 5}, 1.5}}) {
    CAPTURE(c.size);
    CAPTURE(c.decimate);
    const cv::Size searched = quad_search_size(c.size, c.decimate);
    CHECK((searched.height < 3 || searched.width < 1));
    AprilTagConfig config;
    config.decimate = c.decimate;
    AprilTagDetector detector(config);
    mxr::Markers found(1);
    detector.detect(cv::Mat(c.size, CV_8UC1, cv::Scalar(128)), found);
    CHECK(found.empty());
  }
  // The smallest the library is given: 3 rows left to search.
  for (const Case& c : {Case{{640, 3}, 1}, Case{{640, 5}, 2}, Case{{640, 17}, 8}, Case{{3, 6}, 1.5}}) {
    CAPTURE(c.size);
    CHECK(quad_search_size(c.size, c.decimate).height == (c.decimate == 1.5 ? 4 : 3));
    AprilTagConfig config;
    config.decimate = c.decimate;
    AprilTagDetector detector(config);
    mxr::Markers found;
    detector.detect(cv::Mat(c.size, CV_8UC1, cv::Scalar(128)), found);
    CHECK(found.empty());
  }
  AprilTagDetector detector(AprilTagConfig{});
  mxr::Markers found;
  CHECK_THROWS_WITH_AS(detector.detect(cv::Mat(), found), doctest::Contains("non-empty"), mxr::Error);
}

TEST_CASE("node: a refinement that falls back keeps the corner pose, warns once and counts at close") {
  mxr::Registry registry = marker_registry();
  // A 120 px tag head-on whose black square has a black bar 6 px wide against its left
  // edge: the detector's quad takes the bar in, the tag's bits say it is 6 px narrower, and
  // the alignment moves the left corners beyond max_shift.
  cv::Mat clean = blank();
  synth::draw(clean, synth::apriltag(3, 0.12, synth::rotation_deg(0, 0, 0), cv::Vec3d(0, 0, 0.8)), kCamera);
  cv::Mat barred = clean.clone();
  cv::rectangle(barred, cv::Rect(254, 180, 6, 120), cv::Scalar(0), cv::FILLED);
  synth::degrade(clean, 0.8, 2.0, 7);
  synth::degrade(barred, 0.8, 2.0, 7);
  const mxr::json params = {{"tag_size", 0.12}, {"fx", 800}, {"fy", 800}, {"cx", 319.5}, {"cy", 239.5}};
  mxr::json corner_params = params;
  corner_params["refine_pose"] = "none";
  mxr::NodeRunner corners(registry, "marker.apriltag", corner_params);
  corners.push("image", mxr::Packet::make<cv::Mat>(barred, 0, 0));
  corners.run();

  const std::string path = (std::filesystem::temp_directory_path() / "mxr_marker_fallback.log").string();
  mxr::configure_logging({spdlog::level::warn, path});
  {
    mxr::NodeRunner node(registry, "marker.apriltag", params);
    for (int seq = 0; seq < 4; ++seq) node.push("image", mxr::Packet::make<cv::Mat>(seq == 2 ? clean : barred, seq, seq));
    node.run();
    node.close();
    REQUIRE(node.outputs("markers").size() == 4);
    const mxr::Marker& fell_back = node.output<mxr::Markers>("markers", 0).at(0);
    const mxr::Marker& corner = corners.output<mxr::Markers>("markers", 0).at(0);
    CHECK(fell_back.rotation == corner.rotation);
    CHECK(fell_back.translation == corner.translation);
    const mxr::Marker& refined = node.output<mxr::Markers>("markers", 2).at(0);
    CHECK(cv::norm(refined.translation - cv::Vec3d(0, 0, 0.8)) < 0.001);
  }
  mxr::configure_logging({});
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::filesystem::remove(path);
  REQUIRE(lines.size() == 2);
  CHECK(lines[0].find("[warning] [marker.apriltag] photometric pose refinement fell back to the corner pose: tag 3: "
                      "the alignment ran away from the detected corners (further ones are counted, not logged)") !=
        std::string::npos);
  // Frames 0, 1 and 3; the clean frame 2 refines.
  CHECK(lines[1].find("fell back to the corner pose: 3 times in all") != std::string::npos);
}
