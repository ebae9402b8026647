// Scene descriptions (the `objects` param) and meshes: bad descriptions are errors that
// name the object and field; OBJ files load through tinyobjloader.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>

#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "render/mesh.hpp"
#include "render/scene.hpp"
#include "runtime/node_runner.hpp"

using namespace mxr::render;
using mxr::json;

namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace

TEST_CASE("parse_scene reads every field") {
  const json objects = json::parse(R"([
    {"name": "box", "shape": "cube", "marker": 3, "offset": [0.1, 0.2, -0.3],
     "rotation": [0, 0, 90], "scale": [0.1, 0.2, 0.3], "colour": [1, 0, 0.5],
     "highlight": [0, 1, 0], "lit": false},
    {"name": "ball", "shape": "sphere", "scale": 0.05}
  ])");
  const auto scene = parse_scene(objects);
  REQUIRE(scene.size() == 2);
  CHECK(scene[0].marker == 3);
  CHECK(scene[0].shape == Shape::Cube);
  CHECK(scene[0].scale.z == doctest::Approx(0.3));
  CHECK(scene[0].colour.b == doctest::Approx(0.5f));
  CHECK_FALSE(scene[0].lit);
  CHECK(scene[1].marker == -1);  // fixed in the camera frame
  CHECK(scene[1].scale.x == doctest::Approx(0.05));
  CHECK(scene[1].lit);

  // local(): scale, then rotate 90 degrees about z, then offset.
  const glm::dvec4 p = scene[0].local() * glm::dvec4(0.5, 0, 0, 1);  // +x face centre
  CHECK(p.x == doctest::Approx(0.1));
  CHECK(p.y == doctest::Approx(0.2 + 0.05));
  CHECK(p.z == doctest::Approx(-0.3));
}

TEST_CASE("parse_scene rejects bad descriptions, saying which object and field") {
  const auto error_of = [](const char* text) { return check_scene(json::parse(text)); };
  CHECK(error_of(R"([{"name": "a", "shape": "cone"}])").find("objects[0].shape: must be one of cube") == 0);
  CHECK(error_of(R"([{"shape": "cube"}])").find("objects[0].name") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube"}, {"name": "b", "shape": "cube", "size": 2}])")
            .find("objects[1]: unknown field \"size\"") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube", "colour": [255, 0, 0]}])").find("objects[0].colour") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube", "offset": [1, 2]}])").find("objects[0].offset") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube", "scale": -1}])").find("objects[0].scale") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube", "marker": -2}])").find("objects[0].marker") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube"}, {"name": "a", "shape": "axes"}])")
            .find("used twice") != std::string::npos);
  CHECK(error_of(R"([{"name": "a", "shape": "mesh"}])").find("objects[0].mesh") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "mesh", "mesh": "no/such/dwarf.obj"}])")
            .find("objects[0].mesh: no such file \"no/such/dwarf.obj\"") == 0);
  CHECK(error_of(R"({"name": "a"})").find("objects: must be an array") == 0);
  CHECK(error_of(R"([{"name": "a", "shape": "cube"}])").empty());
}

TEST_CASE("a bad scene is an error when the node loads, before any frame") {
  mxr::Registry registry;
  mxr::register_vision_types(registry.port_types());
  mxr::register_render_nodes(registry);
  const json params = {{"objects", json::parse(R"([{"name": "dwarf", "shape": "mesh", "mesh": "missing.obj"}])")}};
  std::string message;
  try {
    mxr::NodeRunner runner(registry, "render.scene", params);
  } catch (const mxr::Error& e) {
    message = e.what();
  }
  CHECK(message.find("/params/objects") != std::string::npos);
  CHECK(message.find("no such file \"missing.obj\"") != std::string::npos);
}

TEST_CASE("primitives fit the unit cube and have unit normals") {
  for (const MeshData& m : {make_cube(), make_sphere(), make_arrow(), make_plane(), make_axes()}) {
    REQUIRE_FALSE(m.indices.empty());
    CHECK(m.indices.size() % 3 == 0);
    glm::vec3 lo(1e9f), hi(-1e9f);
    for (const auto& v : m.vertices) {
      lo = glm::min(lo, v.position);
      hi = glm::max(hi, v.position);
      CHECK(glm::length(v.normal) == doctest::Approx(1.0f).epsilon(1e-5));
    }
    for (std::uint32_t i : m.indices) CHECK(i < m.vertices.size());
    CHECK(lo.x >= -0.5f - 1e-6f);
    CHECK(hi.x <= 1.0f + 1e-6f);
  }
  const MeshData cube = make_cube();
  CHECK(cube.indices.size() == 36);  // 6 faces x 2 triangles
}

TEST_CASE("load_obj triangulates faces and fills in missing normals") {
  const std::string path = write_temp("mxr_test_quad.obj",
                                      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\n"
                                      "f 1 2 3 4\nf 1 2 5\n");
  const MeshData m = load_obj(path);
  CHECK(m.indices.size() == 9);  // quad -> 2 triangles, plus 1
  CHECK(std::abs(m.vertices[0].normal.z) == doctest::Approx(1.0f));
  std::filesystem::remove(path);

  const std::string empty = write_temp("mxr_test_empty.obj", "# nothing\nv 0 0 0\n");
  CHECK_THROWS_WITH_AS(load_obj(empty), doctest::Contains("holds no triangles"), mxr::Error);
  std::filesystem::remove(empty);
}

TEST_CASE("OBJ faces that refer to vertices or normals the file lacks are errors naming the face") {
  // tinyobjloader's own triangulation read vertex 3 of a one-vertex file (heap overread).
  CHECK_THROWS_WITH_AS(parse_obj("v 0 0 0\nf 1 2 3\n", "m.obj"),
                       "mesh \"m.obj\": face 1 refers to vertex 2, but the file has 1", mxr::Error);
  CHECK_THROWS_WITH_AS(parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n", "m.obj"),
                       "mesh \"m.obj\": face 1 refers to normal 2, but the file has 1", mxr::Error);
  CHECK_THROWS_WITH_AS(parse_obj("v 0 0 1e39\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "m.obj"),
                       "mesh \"m.obj\": a vertex coordinate is not a finite number", mxr::Error);
  std::string big = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf";
  for (int i = 0; i < 256; ++i) big += " " + std::to_string(1 + i % 3);
  CHECK_THROWS_WITH_AS(parse_obj(big + "\n", "m.obj"), "mesh \"m.obj\": face 1 has more than 255 corners", mxr::Error);
  // Relative indices and a pentagon split as a fan; a mtllib line opens no file.
  const MeshData m = parse_obj("mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf -5 -4 -3 -2 -1\n", "m.obj");
  CHECK(m.indices.size() == 9);
}

TEST_CASE("marker ids in objects do not wrap") {
  // get<int>() made 4294967297 marker 1.
  CHECK(check_scene(json::parse(R"([{"name": "a", "shape": "cube", "marker": 4294967297}])")) ==
        "objects[0].marker: must be a marker id >= 0 (got 4294967297)");
  CHECK(check_scene(json::parse(R"([{"name": "a", "shape": "cube", "marker": 2147483647}])")).empty());
}
