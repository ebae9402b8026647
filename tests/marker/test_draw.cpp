// marker.draw: outlines, first-corner box and axes land on the pixels they should.
#include <doctest/doctest.h>

#include "nodes/marker/draw.hpp"
#include "nodes/marker/pose.hpp"
#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"

using namespace mxr::marker;

namespace {

// Antialiased lines blend into the background: a pixel "is" channel c when c dominates.
bool near_colour(const cv::Mat& bgr, cv::Point2f p, int channel, int radius = 2) {
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      cv::Point q(cvRound(p.x) + dx, cvRound(p.y) + dy);
      if (!q.inside(cv::Rect(0, 0, bgr.cols, bgr.rows))) continue;
      cv::Vec3b v = bgr.at<cv::Vec3b>(q);
      if (v[channel] > 100 && v[(channel + 1) % 3] < 60 && v[(channel + 2) % 3] < 60) return true;
    }
  return false;
}

}  // namespace

TEST_CASE("marker.draw: outline on the edges, axes from the pose, gray input becomes BGR") {
  mxr::Registry registry;
  mxr::register_vision_types(registry.port_types());
  mxr::register_marker_nodes(registry);
  mxr::CameraModel cam = mxr::pinhole_camera(500, 500, 160, 120);

  mxr::Marker m;
  m.id = 42;
  m.has_pose = true;
  m.translation = cv::Vec3d(0, 0, 1);
  m.corners = project_marker(0.2, m.rotation, m.translation, cam);  // (110,70) .. (210,170)
  m.centre = cv::Point2f(160, 120);

  mxr::NodeRunner node(registry, "marker.draw",
                       {{"axis_length", 0.08}, {"thickness", 1}, {"fx", 500}, {"fy", 500}, {"cx", 160}, {"cy", 120}});
  node.push("image", mxr::Packet::make<cv::Mat>(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1, 1));
  node.push("markers", mxr::Packet::make<mxr::Markers>({m}, 1, 1));
  node.run();
  const cv::Mat& out = node.output<cv::Mat>("image", 0);
  REQUIRE(out.type() == CV_8UC3);
  const int green = 1, red = 2;
  // Middle of the top and the right edge: green outline.
  CHECK(near_colour(out, cv::Point2f(160, 70), green));
  CHECK(near_colour(out, cv::Point2f(210, 120), green));
  // Far from any drawing: untouched.
  CHECK(out.at<cv::Vec3b>(20, 20) == cv::Vec3b(0, 0, 0));
  // The x axis runs right from the centre to 0.08 m * 500 px / 1 m = 40 px.
  CHECK(near_colour(out, cv::Point2f(190, 120), red, 1));
  // Without a pose no axes: the same point stays dark.
  m.has_pose = false;
  mxr::NodeRunner plain(registry, "marker.draw", {{"thickness", 1}});
  plain.push("image", mxr::Packet::make<cv::Mat>(cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0)), 1, 1));
  plain.push("markers", mxr::Packet::make<mxr::Markers>({m}, 1, 1));
  plain.run();
  const cv::Mat& bare = plain.output<cv::Mat>("image", 0);
  CHECK_FALSE(near_colour(bare, cv::Point2f(190, 120), red, 1));
  CHECK(near_colour(bare, cv::Point2f(160, 70), green));
}
