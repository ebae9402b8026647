// The render side of a scene (nodes/scene.hpp): meshes in each object's own metres, a bad
// scene is an error at load; OBJ files load through tinyobjloader.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>

#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "render/mesh.hpp"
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

TEST_CASE("a bad scene is an error when the node loads, before any frame") {
  mxr::Registry registry;
  mxr::register_vision_types(registry.port_types());
  mxr::register_render_nodes(registry);
  const json params = {{"fx", 500.0},
                       {"scene", json::parse(R"([{"name": "dwarf", "shape": "mesh", "mesh": "missing.obj",
                                                   "half": [0.1, 0.1, 0.1]}])")}};
  std::string message;
  try {
    mxr::NodeRunner runner(registry, "render.scene", params);
  } catch (const mxr::Error& e) {
    message = e.what();
  }
  CHECK(message.find("/params/scene") != std::string::npos);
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

TEST_CASE("mesh_for: primitives fill their box, OBJ meshes fit theirs uniformly, centred") {
  const auto bounds = [](const MeshData& m) {
    glm::vec3 lo(1e9f), hi(-1e9f);
    for (const auto& v : m.vertices) {
      lo = glm::min(lo, v.position);
      hi = glm::max(hi, v.position);
    }
    return std::make_pair(lo, hi);
  };
  mxr::SceneObject box;
  box.shape = mxr::SceneShape::Box;
  box.half = {0.05, 0.02, 0.01};
  auto [lo, hi] = bounds(mesh_for(box));
  CHECK(hi.x == doctest::Approx(0.05f));
  CHECK(lo.y == doctest::Approx(-0.02f));
  CHECK(hi.z == doctest::Approx(0.01f));
  box.shape = mxr::SceneShape::Arrow;  // the head is as wide as the box
  std::tie(lo, hi) = bounds(mesh_for(box));
  CHECK(lo.x == doctest::Approx(-0.05f));
  CHECK(hi.y == doctest::Approx(0.02f));
  for (const auto& v : mesh_for(box).vertices) CHECK(glm::length(v.normal) == doctest::Approx(1.0f).epsilon(1e-5));

  const std::string path = write_temp("mxr_test_tall.obj", "v 1 1 1\nv 3 1 1\nv 1 5 1\nf 1 2 3\n");
  mxr::SceneObject mesh;
  mesh.shape = mxr::SceneShape::Mesh;
  mesh.mesh = path;
  mesh.half = {0.1, 0.1, 0.1};
  std::tie(lo, hi) = bounds(mesh_for(mesh));
  // 2 x 4 units into a 0.2 m box: 0.05 m per unit, centred.
  CHECK(lo.x == doctest::Approx(-0.05f));
  CHECK(hi.y == doctest::Approx(0.1f));
  CHECK(lo.z == doctest::Approx(0.0f));
  std::filesystem::remove(path);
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
  CHECK(mxr::check_scene_param(json::parse(R"([{"name": "a", "shape": "cube", "half": 0.05, "marker": 4294967297}])")) ==
        "objects[0].marker: must be a marker id >= 0 (got 4294967297)");
  CHECK(mxr::check_scene_param(json::parse(R"([{"name": "a", "shape": "cube", "half": 0.05, "marker": 2147483647}])")).empty());
}
