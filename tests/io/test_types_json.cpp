// The struct port types' JSON views read back (nodes/types.hpp *_from_json): what
// source.push and a Python node's emit make from dicts and lists. A value survives
// to_json -> from_json -> to_json unchanged, and a wrong one is refused naming its field.
#include <doctest/doctest.h>

#include "nodes/types.hpp"
#include "tests/support/error_of.hpp"

using namespace mxr;
using mxr::testing::error_of;

namespace {

Blobs2d some_blobs() {
  Blob2d b;
  b.bbox = {3, 4, 20, 30};
  b.ellipse = cv::RotatedRect({13.5f, 19.25f}, {18.f, 28.5f}, 12.5f);
  b.centre = {13.25f, 19.5f};
  b.area = 412.5;
  return {b, Blob2d{}};
}

Markers some_markers() {
  Marker plain;
  plain.id = 7;
  plain.family = "tag36h11";
  plain.corners = {cv::Point2f{10, 10}, {30, 10}, {30, 30}, {10, 30}};
  plain.centre = {20, 20};
  plain.hamming = 1;
  plain.decision_margin = 55.5f;
  Marker posed = plain;
  posed.id = 8;
  posed.has_pose = true;
  posed.rotation = cv::Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 1);
  posed.translation = {0.05, -0.02, 0.6};
  posed.reprojection_error = 0.25;
  return {plain, posed};
}

}  // namespace

TEST_CASE("types: blobs2d spheres3d markers and events survive to_json and back") {
  Blobs2d blobs = some_blobs();
  CHECK(to_json(blobs2d_from_json(to_json(blobs))) == to_json(blobs));
  Blobs2d back = blobs2d_from_json(to_json(blobs));
  REQUIRE(back.size() == 2);
  CHECK(back[0].bbox == blobs[0].bbox);
  CHECK(back[0].ellipse.angle == doctest::Approx(12.5));

  Spheres3d spheres = {{{0.1, -0.2, 0.75}, 0.04, 2}, {{1, 2, 3}, 0.5, -1}};
  CHECK(to_json(spheres3d_from_json(to_json(spheres))) == to_json(spheres));
  CHECK(spheres3d_from_json(to_json(spheres))[0].centre == spheres[0].centre);

  Markers markers = some_markers();
  CHECK(to_json(markers_from_json(to_json(markers))) == to_json(markers));
  Markers m = markers_from_json(to_json(markers));
  CHECK_FALSE(m[0].has_pose);
  CHECK(m[1].has_pose);
  CHECK(m[1].rotation == markers[1].rotation);

  Events events = {{"enter", "cube", 0, -0.01}, {"exit", "ball", 1, 0.2}};
  CHECK(to_json(events_from_json(to_json(events))) == to_json(events));
  CHECK(spheres3d_from_json(json::array()).empty());
}

TEST_CASE("types: optional fields take their defaults") {
  Spheres3d s = spheres3d_from_json(json::parse(R"([{"centre": [0, 0, 1], "radius": 0.1}])"));
  REQUIRE(s.size() == 1);
  CHECK(s[0].blob == -1);
  Markers m = markers_from_json(json::parse(
      R"([{"id": 3, "family": "aruco4x4", "corners": [[0,0],[1,0],[1,1],[0,1]], "centre": [0.5, 0.5]}])"));
  REQUIRE(m.size() == 1);
  CHECK(m[0].hamming == 0);
  CHECK_FALSE(m[0].has_pose);
}

TEST_CASE("types: a wrong value is refused naming its field and what was expected") {
  auto spheres = [](const char* text) { return error_of([&] { spheres3d_from_json(json::parse(text)); }); };
  CHECK(spheres(R"({"centre": [0, 0, 1]})") == R"(/: expected an array, got {"centre":[0,0,1]})");
  CHECK(spheres(R"([{"centre": [0, 0], "radius": 1}])") == "/0/centre: expected an array of 3 numbers, got [0,0]");
  CHECK(spheres(R"([{"centre": [0, 0, 1], "radius": "big"}])") == R"(/0/radius: expected a number, got "big")");
  CHECK(spheres(R"([{"centre": [0, 0, 1]}])") == R"(/0: missing field "radius")");
  CHECK(spheres(R"([{"centre": [0, 0, 1], "radius": 1, "blob": 1.5}])") == "/0/blob: expected an integer, got 1.5");
  CHECK(spheres(R"([{"centre": [0, 0, 1], "radius": 1, "radus": 1}])") ==
        R"(/0: unknown field "radus" (the fields are centre, radius, blob))");

  json marker = to_json(some_markers())[1];
  marker.erase("translation");
  CHECK(error_of([&] { markers_from_json(json::array({marker})); }) == R"(/0: missing field "translation")");
  marker = to_json(some_markers())[0];
  marker["corners"][2] = "x";
  CHECK(error_of([&] { markers_from_json(json::array({marker})); }) ==
        R"(/0/corners/2: expected an array of 2 numbers, got "x")");
  CHECK(error_of([&] { events_from_json(json::parse(R"([{"kind": "bump", "object": "a", "sphere": 0, "distance": 0}])")); }) ==
        R"(/0/kind: expected "enter", "stay" or "exit", got "bump")");
  CHECK(error_of([&] { blobs2d_from_json(json::parse(R"([{"bbox": [0, 0, 2.5, 1]}])")); }) ==
        "/0/bbox: expected an array of 4 integers (x, y, width, height), got [0,0,2.5,1]");
}

TEST_CASE("types: packet_from_json makes a packet of the port's type and names the type in errors") {
  PortTypeRegistry types;
  register_vision_types(types);
  std::optional<Packet> p = packet_from_json(*types.find("spheres3d"), to_json(Spheres3d{{{0, 0, 1}, 0.1, 0}}), 4, 99);
  REQUIRE(p);
  CHECK(p->seq() == 4);
  CHECK(p->capture() == 99);
  CHECK(p->get<Spheres3d>().size() == 1);
  CHECK_FALSE(packet_from_json(*types.find("image.bgr8"), json::array(), 0, 0));
  CHECK_FALSE(packet_from_json(*types.find("rig"), json::object(), 0, 0));
  CHECK(error_of([&] { packet_from_json(*types.find("events"), json::parse("[1]"), 0, 0); }) ==
        "'events' at /0: expected an object, got 1");
}
