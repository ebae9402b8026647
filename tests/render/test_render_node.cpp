// render.scene rendered headless (EGL surfaceless, llvmpipe) and read back: pixels are
// checked against cv::projectPoints and the input video.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/register_all.hpp"
#include "nodes/scene.hpp"
#include "nodes/types.hpp"
#include "render/camera.hpp"
#include "runtime/node_runner.hpp"

using mxr::json;

namespace {

const double kFx = 525, kFy = 530, kCx = 318.3, kCy = 241.6;
const int kW = 640, kH = 480;

const mxr::Registry& registry() {
  static const mxr::Registry r = [] {
    mxr::Registry reg;
    mxr::register_vision_types(reg.port_types());
    mxr::register_render_nodes(reg);
    return reg;
  }();
  return r;
}

json camera_params() { return {{"fx", kFx}, {"fy", kFy}, {"cx", kCx}, {"cy", kCy}}; }

cv::Matx33d camera_matrix(double fx, double fy, double cx, double cy) {
  return {fx, 0, cx, 0, fy, cy, 0, 0, 1};
}

cv::Mat noise_video(std::uint64_t seed) {
  cv::Mat m(kH, kW, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

mxr::Marker marker_at(int id, cv::Vec3d rvec, cv::Vec3d t) {
  mxr::Marker m;
  m.id = id;
  m.has_pose = true;
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  m.rotation = cv::Matx33d(R);
  m.translation = t;
  return m;
}

// The 8 corners of a cube of edge `edge` centred at `centre` (marker frame), in pixels.
std::vector<cv::Point2f> cube_pixels(const cv::Matx33d& K, cv::Vec3d rvec, cv::Vec3d tvec,
                                     cv::Point3d centre, double edge) {
  std::vector<cv::Point3d> corners;
  for (int i = 0; i < 8; ++i)
    corners.push_back(centre + cv::Point3d((i & 1 ? 0.5 : -0.5) * edge, (i & 2 ? 0.5 : -0.5) * edge,
                                           (i & 4 ? 0.5 : -0.5) * edge));
  std::vector<cv::Point2d> px;
  cv::projectPoints(corners, rvec, tvec, K, cv::noArray(), px);
  return {px.begin(), px.end()};
}

// Compares a rendered silhouette with the convex hull of projected corners: every pixel
// more than 1 px inside must be covered, none more than 1 px outside may be, and each
// silhouette corner must have a covered pixel within 1 px.
// Also counts pixels that differ from ideal rasterization (covered iff the pixel centre
// is inside) by more than 0.1 px from an edge.
struct Silhouette {
  int missed_inside = 0, covered_outside = 0, covered = 0, off_ideal = 0;
  double worst_corner = 0;
};

Silhouette check_silhouette(const cv::Mat& mask, const std::vector<cv::Point2f>& points) {
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  Silhouette s;
  std::vector<cv::Point2f> covered;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      const double d = cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), true);
      const bool on = mask.at<std::uint8_t>(y, x) != 0;
      if (on) covered.emplace_back(static_cast<float>(x), static_cast<float>(y));
      if (d > 1 && !on) ++s.missed_inside;
      if (d < -1 && on) ++s.covered_outside;
      if (std::abs(d) > 0.1 && on != (d > 0)) ++s.off_ideal;
    }
  s.covered = static_cast<int>(covered.size());
  // Distance from each silhouette corner to the nearest covered pixel (its square).
  for (const auto& c : hull) {
    double best = 1e9;
    for (const auto& p : covered) {
      const double dx = std::max(std::abs(p.x - c.x) - 0.5, 0.0);
      const double dy = std::max(std::abs(p.y - c.y) - 0.5, 0.0);
      best = std::min(best, std::hypot(dx, dy));
    }
    s.worst_corner = std::max(s.worst_corner, best);
  }
  return s;
}

// Pixels that differ in any channel (a grey conversion would miss a blue step of 1).
cv::Mat differs(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  return (channels[0] | channels[1] | channels[2]) > 0;
}

void require_silhouette(const Silhouette& s) {
  CAPTURE(s.missed_inside);
  CAPTURE(s.covered_outside);
  CAPTURE(s.worst_corner);
  CAPTURE(s.off_ideal);
  CHECK(s.covered > 100);
  CHECK(s.missed_inside == 0);
  CHECK(s.covered_outside == 0);
  CHECK(s.worst_corner <= 1.0);
  CHECK(s.off_ideal == 0);
}

const char* kCubeOnMarker = R"([{"name": "box", "shape": "cube", "marker": 7,
  "offset": [0, 0, -0.025], "half": 0.025, "colour": [1, 0, 0]}])";

}  // namespace

TEST_CASE("mono AR: with no object in view the output is the input video, bit for bit") {
  json params = camera_params();
  params["scene"] = json::parse(kCubeOnMarker);
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat video = noise_video(1);
  r.push<cv::Mat>("video", video, 1);
  r.push<mxr::Markers>("markers", {marker_at(3, {0.1, 0.2, 0}, {0, 0, 0.5})}, 1);  // not id 7
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  REQUIRE(out.size() == video.size());
  CHECK(cv::norm(out, video, cv::NORM_INF) == 0);
}

TEST_CASE("a software rasteriser draws on the node's thread: no llvmpipe threads of its own") {
  const char* before = std::getenv("LP_NUM_THREADS");
  const std::string users = before ? before : "";
  json params = camera_params();
  params["scene"] = json::parse(kCubeOnMarker);
  mxr::NodeRunner r(registry(), "render.scene", params);
  r.push<cv::Mat>("video", noise_video(1), 1);
  r.run();
  REQUIRE(std::getenv("LP_NUM_THREADS") != nullptr);
  if (!users.empty()) {  // the user's own setting stands
    CHECK(std::string(std::getenv("LP_NUM_THREADS")) == users);
    return;
  }
  CHECK(std::string(std::getenv("LP_NUM_THREADS")) == "0");
  int raster_threads = 0;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    raster_threads += name.rfind("llvmpipe", 0) == 0;
  }
  CHECK(raster_threads == 0);
}

TEST_CASE("mono AR: a cube on a marker covers the pixels cv::projectPoints gives it") {
  struct Pose {
    cv::Vec3d rvec, tvec;
  };
  const Pose poses[] = {{{0.0, 0.0, 0.0}, {0.0, 0.0, 0.6}},
                        {{0.4, -0.3, 0.2}, {0.05, -0.03, 0.5}},
                        {{-0.7, 0.5, 1.1}, {-0.08, 0.06, 0.7}},
                        {{2.6, 0.3, -0.4}, {0.02, 0.01, 0.35}}};
  const cv::Mat video = noise_video(2);
  json params = camera_params();
  params["scene"] = json::parse(kCubeOnMarker);
  mxr::NodeRunner r(registry(), "render.scene", params);
  int seq = 1;
  for (const Pose& p : poses) {
    r.push<cv::Mat>("video", video, seq);
    r.push<mxr::Markers>("markers", {marker_at(7, p.rvec, p.tvec)}, seq);
    ++seq;
  }
  r.run();
  REQUIRE(r.outputs("image").size() == std::size(poses));
  for (std::size_t i = 0; i < std::size(poses); ++i) {
    CAPTURE(i);
    const cv::Mat& out = r.output<cv::Mat>("image", i);
    const cv::Mat mask = differs(out, video);
    require_silhouette(check_silhouette(
        mask, cube_pixels(camera_matrix(kFx, kFy, kCx, kCy), poses[i].rvec, poses[i].tvec,
                          {0, 0, -0.025}, 0.05)));
  }
}

TEST_CASE("side_by_side AR with a rig: each eye over its own video, with its own camera") {
  // Two rig packets: the second (a recalibration) must replace the first. Each eye is a
  // camera of the rectified pair: P1 = K1 [I | 0], P2 = K2 [I | t].
  std::array<mxr::Rig, 2> rigs;
  std::array<cv::Matx33d, 2> k1, k2;
  std::array<cv::Vec3d, 2> t;
  for (int i = 0; i < 2; ++i) {
    k1[i] = camera_matrix(520, 520, 322.5, 236.0);
    k2[i] = camera_matrix(520, 520, 312.0 + 15 * i, 236.0);
    t[i] = {-0.07 - 0.05 * i, 0, 0};
    rigs[i].image_size = {kW, kH};
    rigs[i].P1 = cv::Mat::zeros(3, 4, CV_64F);
    cv::Mat(k1[i]).copyTo(rigs[i].P1.colRange(0, 3));
    rigs[i].P2 = cv::Mat::zeros(3, 4, CV_64F);
    cv::Mat(k2[i]).copyTo(rigs[i].P2.colRange(0, 3));
    cv::Mat(k2[i] * t[i]).copyTo(rigs[i].P2.col(3));
  }
  const cv::Vec3d rvec(0.3, 0.4, -0.2), tvec(0.01, 0.02, 0.45);

  json params;
  params["stereo"] = "side_by_side";
  params["scene"] = json::parse(kCubeOnMarker);
  mxr::NodeRunner r(registry(), "render.scene", params, {"rig"});
  // Odd blue everywhere: no video pixel can equal the pure red cube (blue 0) and hide it.
  const cv::Mat left = noise_video(3) | cv::Scalar(1, 0, 0), right = noise_video(4) | cv::Scalar(1, 0, 0);
  for (int i = 0; i < 2; ++i) {
    r.push<mxr::Rig>("rig", rigs[i], i + 1);
    r.push<cv::Mat>("video", left, i + 1);
    r.push<cv::Mat>("video_right", right, i + 1);
    r.push<mxr::Markers>("markers", {marker_at(7, rvec, tvec)}, i + 1);
  }
  r.run();
  REQUIRE(r.outputs("image").size() == 2);
  for (int i = 0; i < 2; ++i) {
    CAPTURE(i);
    const cv::Mat& out = r.output<cv::Mat>("image", i);
    REQUIRE(out.size() == cv::Size(2 * kW, kH));
    require_silhouette(check_silhouette(differs(out(cv::Rect(0, 0, kW, kH)), left),
                                        cube_pixels(k1[i], rvec, tvec, {0, 0, -0.025}, 0.05)));
    // The right camera sees the marker at pose + t.
    require_silhouette(check_silhouette(differs(out(cv::Rect(kW, 0, kW, kH)), right),
                                        cube_pixels(k2[i], rvec, tvec + t[i], {0, 0, -0.025}, 0.05)));
  }
}

TEST_CASE("render.scene takes its camera once: a rig edge, a camera file, or fx..cy") {
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry(), "render.scene"), doctest::Contains("no intrinsics"),
                       mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry(), "render.scene", camera_params(), {"rig"}),
                       doctest::Contains("give the camera once"), mxr::Error);
  const std::string path = (std::filesystem::temp_directory_path() / "mxr_render_camera.yml").string();
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(camera_matrix(kFx, kFy, kCx, kCy)) << "image_width" << 320
       << "image_height" << 240;
  }
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry(), "render.scene", {{"camera", path}}),
                       doctest::Contains("the camera file is for 320x240"), mxr::Error);
  mxr::NodeRunner from_file(registry(), "render.scene", {{"camera", path}, {"width", 320}, {"height", 240}});
  std::filesystem::remove(path);
  // A rig edge with no rig yet is an error, not a frame drawn with some other camera.
  mxr::NodeRunner waiting(registry(), "render.scene", json::object(), {"rig"});
  waiting.push<cv::Mat>("video", noise_video(2), 1);
  CHECK_THROWS_WITH_AS(waiting.run(), doctest::Contains("no rig has arrived"), mxr::Error);
}

TEST_CASE("top_bottom puts the left eye on top, the right eye below") {
  json params = camera_params();
  params["stereo"] = "top_bottom";
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat left = noise_video(5), right = noise_video(6);
  r.push<cv::Mat>("video", left, 1);
  r.push<cv::Mat>("video_right", right, 1);
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  REQUIRE(out.size() == cv::Size(kW, 2 * kH));
  CHECK(cv::norm(out(cv::Rect(0, 0, kW, kH)), left, cv::NORM_INF) == 0);
  CHECK(cv::norm(out(cv::Rect(0, kH, kW, kH)), right, cv::NORM_INF) == 0);
}

TEST_CASE("side_by_side without a right video shows the one video in both eyes") {
  json params = camera_params();
  params["stereo"] = "side_by_side";
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat left = noise_video(7);
  r.push<cv::Mat>("video", left, 1);
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  CHECK(cv::norm(out(cv::Rect(0, 0, kW, kH)), left, cv::NORM_INF) == 0);
  CHECK(cv::norm(out(cv::Rect(kW, 0, kW, kH)), left, cv::NORM_INF) == 0);
}

TEST_CASE("anaglyph: red from the left eye, green and blue from the right eye") {
  json params = camera_params();
  params["stereo"] = "anaglyph";
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat left = noise_video(8), right = noise_video(9);
  r.push<cv::Mat>("video", left, 1);
  r.push<cv::Mat>("video_right", right, 1);
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  REQUIRE(out.size() == cv::Size(kW, kH));
  std::vector<cv::Mat> o, l, rt;
  cv::split(out, o);
  cv::split(left, l);
  cv::split(right, rt);
  CHECK(cv::norm(o[2], l[2], cv::NORM_INF) == 0);   // R
  CHECK(cv::norm(o[1], rt[1], cv::NORM_INF) == 0);  // G
  CHECK(cv::norm(o[0], rt[0], cv::NORM_INF) == 0);  // B
}

TEST_CASE("off-axis stereo: a point at depth W has parallax B (1 - S / W) within 1 px") {
  const double B = 0.065, S = 1.2;
  for (double W : {0.6, 1.2, 2.4, 12.0}) {
    CAPTURE(W);
    // A small sphere in the camera frame, sized to stay ~20 px wide at any depth.
    json params = camera_params();
    params["stereo"] = "side_by_side";
    params["interaxial"] = B;
    params["screen_depth"] = S;
    params["scene"] = json::array({{{"name", "dot"}, {"shape", "sphere"}, {"offset", {0.0, 0.0, W}},
                                      {"radius", 10 * W / kFx}, {"colour", {1, 1, 1}}, {"lit", false}}});
    mxr::NodeRunner r(registry(), "render.scene", params);
    r.push<mxr::Markers>("markers", {}, 1);  // virtual only: any input fires the node
    r.run();
    const cv::Mat& out = r.output<cv::Mat>("image", 0);
    std::array<double, 2> x{};
    for (int eye = 0; eye < 2; ++eye) {
      cv::Mat gray;
      cv::cvtColor(out(cv::Rect(eye * kW, 0, kW, kH)), gray, cv::COLOR_BGR2GRAY);
      const cv::Moments m = cv::moments(gray > 0, true);
      REQUIRE(m.m00 > 50);
      x[eye] = m.m10 / m.m00;
    }
    const mxr::CameraModel K = mxr::pinhole_camera(kFx, kFy, kCx, kCy, {kW, kH});
    const double expected = mxr::render::parallax_px(K, B, S, W);
    CAPTURE(expected);
    CHECK(std::abs((x[1] - x[0]) - expected) <= 1.0);
  }
}

TEST_CASE("quad_buffer without a window is an error naming modes that work") {
  json params = camera_params();
  params["stereo"] = "quad_buffer";
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(registry(), "render.scene", params),
                       doctest::Contains("use side_by_side, top_bottom or anaglyph"), mxr::Error);
}

TEST_CASE("a video of the wrong size is an error that gives both sizes") {
  mxr::NodeRunner r(registry(), "render.scene", camera_params());
  r.push<cv::Mat>("video", cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(0)), 1);
  CHECK_THROWS_WITH_AS(r.run(), doctest::Contains("must be 640x480 8-bit BGR (params width, height), got 320x240"),
                       mxr::Error);
}

TEST_CASE("the state input draws each object as interact.collision left it: colour, shown, turned") {
  const json scene = json::array({{{"name", "button"}, {"shape", "box"}, {"offset", {0, 0, 0.5}},
                                   {"half", {0.05, 0.01, 0.01}}, {"colour", {1, 0, 0}}, {"lit", false}}});
  json params = camera_params();
  params["scene"] = scene;
  mxr::NodeRunner r(registry(), "render.scene", params);
  mxr::SceneState state = mxr::initial_state(std::make_shared<const mxr::Scene>(mxr::load_scene(scene)));
  mxr::place_objects({}, state);
  std::vector<mxr::SceneState> frames(4, state);
  frames[1].objects[0].colour = {0, 1, 0};  // highlighted, or a reaction's colour
  frames[2].objects[0].visible = false;     // hidden by a reaction
  cv::Rodrigues(cv::Vec3d(0, 0, CV_PI / 2), frames[3].objects[0].rotation);  // turned upright
  for (std::size_t i = 0; i < frames.size(); ++i) r.push<mxr::SceneState>("state", frames[i], static_cast<int>(i) + 1);
  r.run();
  REQUIRE(r.outputs("image").size() == frames.size());
  const cv::Point centre(318, 242), side(318 + 30, 242), above(318, 242 - 30);
  const cv::Vec3b red(0, 0, 255), green(0, 255, 0), black(0, 0, 0);
  CHECK(r.output<cv::Mat>("image", 0).at<cv::Vec3b>(centre) == red);
  CHECK(r.output<cv::Mat>("image", 0).at<cv::Vec3b>(side) == red);  // 5 cm wide: 52 px each side
  CHECK(r.output<cv::Mat>("image", 0).at<cv::Vec3b>(above) == black);
  CHECK(r.output<cv::Mat>("image", 1).at<cv::Vec3b>(centre) == green);
  CHECK(r.output<cv::Mat>("image", 2).at<cv::Vec3b>(centre) == black);
  CHECK(r.output<cv::Mat>("image", 3).at<cv::Vec3b>(side) == black);
  CHECK(r.output<cv::Mat>("image", 3).at<cv::Vec3b>(above) == red);

  // A state from another scene is refused, not drawn with the wrong meshes.
  mxr::NodeRunner other(registry(), "render.scene", params);
  const json elsewhere = json::array({{{"name", "lever"}, {"shape", "cube"}, {"half", 0.01}}});
  other.push<mxr::SceneState>(
      "state", mxr::initial_state(std::make_shared<const mxr::Scene>(mxr::load_scene(elsewhere))), 1);
  CHECK_THROWS_WITH_AS(other.run(), doctest::Contains("another scene"), mxr::Error);
}

TEST_CASE("hand spheres are drawn see-through, with the sphere's projected size") {
  json params = camera_params();
  params["hand_colour"] = {1, 1, 1};
  params["hand_alpha"] = 0.5;
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat black(kH, kW, CV_8UC3, cv::Scalar::all(0));
  mxr::Sphere3d hand;
  hand.centre = {0, 0, 0.5};
  hand.radius = 0.05;
  r.push<cv::Mat>("video", black, 1);
  r.push<mxr::Spheres3d>("spheres", {hand}, 1);
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  const cv::Vec3b c = out.at<cv::Vec3b>(242, 318);
  CHECK(c[0] > 80);   // lit white at half opacity over black: about 113
  CHECK(c[0] < 130);
  const cv::Mat mask = differs(out, black);
  // Projected radius r f / Z (the disc seen from the front; a 24-slice sphere is a bit less).
  const double area = CV_PI * (0.05 * kFx / 0.5) * (0.05 * kFy / 0.5);
  CHECK(cv::countNonZero(mask) == doctest::Approx(area).epsilon(0.04));
}

TEST_CASE("blob boxes are drawn on their bbox's edge pixels in the left eye") {
  json params = camera_params();
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat video = noise_video(10);
  mxr::Blob2d blob;
  blob.bbox = {100, 50, 40, 30};
  r.push<cv::Mat>("video", video, 1);
  r.push<mxr::Blobs2d>("blobs", {blob}, 1);
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  const cv::Vec3b green(0, 255, 0);
  CHECK(out.at<cv::Vec3b>(50, 100) == green);
  CHECK(out.at<cv::Vec3b>(51, 139) == green);
  CHECK(out.at<cv::Vec3b>(79, 120) == green);
  CHECK(out.at<cv::Vec3b>(65, 120) == video.at<cv::Vec3b>(65, 120));  // inside: video
  CHECK(out.at<cv::Vec3b>(49, 100) == video.at<cv::Vec3b>(49, 100));  // just outside
  CHECK(out.at<cv::Vec3b>(50, 140) == video.at<cv::Vec3b>(50, 140));
  const cv::Mat mask = differs(out, video);
  CHECK(cv::countNonZero(mask) == 2 * 40 * 2 + 2 * 26 * 2);  // four 2-px bars
}

TEST_CASE("frames sent downstream are never overwritten by later frames") {
  mxr::NodeRunner r(registry(), "render.scene", camera_params());
  std::vector<cv::Mat> videos;
  for (int i = 0; i < 7; ++i) {  // more frames than the node's pool holds
    videos.push_back(noise_video(100 + i));
    r.push<cv::Mat>("video", videos.back(), i + 1);
  }
  r.run();
  REQUIRE(r.outputs("image").size() == videos.size());
  for (std::size_t i = 0; i < videos.size(); ++i)
    CHECK(cv::norm(r.output<cv::Mat>("image", i), videos[i], cv::NORM_INF) == 0);
}

TEST_CASE("an OBJ mesh renders where its vertices project") {
  const auto path = (std::filesystem::temp_directory_path() / "mxr_test_square.obj").string();
  std::ofstream(path) << "v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\nf 1 2 3 4\n";
  json params = camera_params();
  params["scene"] = json::array({{{"name", "card"}, {"shape", "mesh"}, {"mesh", path},
                                    {"offset", {0.03, -0.02, 0.8}}, {"rotation", {20, 30, 10}},
                                    {"half", {0.1, 0.1, 0.1}}, {"lit", false}, {"colour", {1, 1, 1}}}});
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat video(kH, kW, CV_8UC3, cv::Scalar::all(0));
  r.push<cv::Mat>("video", video, 1);
  r.run();
  std::filesystem::remove(path);
  // The same transform on the CPU: rotate x, then y, then z, then offset.
  cv::Mat Rx, Ry, Rz;
  cv::Rodrigues(cv::Vec3d(20 * CV_PI / 180, 0, 0), Rx);
  cv::Rodrigues(cv::Vec3d(0, 30 * CV_PI / 180, 0), Ry);
  cv::Rodrigues(cv::Vec3d(0, 0, 10 * CV_PI / 180), Rz);
  cv::Mat rvec;
  cv::Rodrigues(Rz * Ry * Rx, rvec);
  std::vector<cv::Point3d> corners = {{-0.1, -0.1, 0}, {0.1, -0.1, 0}, {0.1, 0.1, 0}, {-0.1, 0.1, 0}};
  std::vector<cv::Point2d> px;
  cv::projectPoints(corners, rvec, cv::Vec3d(0.03, -0.02, 0.8), camera_matrix(kFx, kFy, kCx, kCy),
                    cv::noArray(), px);
  require_silhouette(check_silhouette(differs(r.output<cv::Mat>("image", 0), video),
                                      {px.begin(), px.end()}));
}

TEST_CASE("the nearer object hides the farther one, whatever the scene order, and far clips") {
  json params = camera_params();
  params["far"] = 5.0;
  params["scene"] = json::array(
      {{{"name", "near"}, {"shape", "cube"}, {"offset", {0, 0, 0.5}}, {"half", 0.025}, {"colour", {1, 0, 0}}, {"lit", false}},
       {{"name", "far"}, {"shape", "cube"}, {"offset", {0, 0, 1.0}}, {"half", 0.15}, {"colour", {0, 1, 0}}, {"lit", false}},
       {{"name", "beyond"}, {"shape", "cube"}, {"offset", {1.5, 0, 6.0}}, {"half", 0.5}, {"colour", {0, 0, 1}}, {"lit", false}}});
  mxr::NodeRunner r(registry(), "render.scene", params);
  const cv::Mat black(kH, kW, CV_8UC3, cv::Scalar::all(0));
  r.push<cv::Mat>("video", black, 1);
  r.run();
  const cv::Mat& out = r.output<cv::Mat>("image", 0);
  CHECK(out.at<cv::Vec3b>(242, 318) == cv::Vec3b(0, 0, 255));  // near cube in front
  CHECK(out.at<cv::Vec3b>(242, 318 + 60) == cv::Vec3b(0, 255, 0));  // far cube around it
  // Beyond `far`: the blue cube (131 px right of cx, clear of the others) is not drawn.
  cv::Mat blue;
  cv::inRange(out, cv::Scalar(255, 0, 0), cv::Scalar(255, 0, 0), blue);
  CHECK(cv::countNonZero(blue) == 0);
}
