// Triangle meshes for the scene: the primitives of scene.hpp built on the CPU, and OBJ
// files read with tinyobjloader. Uploaded once in open(); drawing never rebuilds them.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "nodes/scene.hpp"

namespace mxr::render {

struct Vertex {
  glm::vec3 position;
  glm::vec3 normal;
  glm::vec3 colour;  // multiplied by the object's colour (white except for axes)
};

struct MeshData {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;  // triangles
};

MeshData make_cube();                                    // edge 1, centred
MeshData make_sphere(int stacks = 16, int slices = 24);  // diameter 1, centred
MeshData make_arrow();  // along +x from -0.5 to 0.5, head 0.4 long and 1 wide, shaft 0.4
MeshData make_plane();  // 1 x 1 in z = 0, centred, normal -z (out of a marker)
MeshData make_axes();   // x red, y green, z blue, 0..1, 0.04 thick

// Reads an OBJ file (triangulated; normals computed per face where the file has none).
// Throws mxr::Error naming the file when it cannot be read, refers to a vertex or normal
// it does not hold, or holds no triangles.
MeshData load_obj(const std::string& path);
// The same for OBJ text; `name` is what messages call it.
MeshData parse_obj(const std::string& text, const std::string& name);

// The mesh of an object's shape in the object's own frame and metres: a primitive scaled
// to its box (2 half; a sphere 2 radius, axes `length`), an OBJ file scaled uniformly
// into its box and centred in it. Drawing it needs only the object's rigid pose.
MeshData mesh_for(const SceneObject& object);

}  // namespace mxr::render
