// OBJ meshes (render.scene objects of shape "mesh") through parse_obj, the text reader
// behind load_obj. Properties: a refused file is an mxr::Error naming it; a mesh that
// reads is triangles whose indices are in range, with finite positions and normals.
#include <cmath>

#include "fuzz/fuzz.hpp"
#include "render/mesh.hpp"
#include "runtime/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  mxr::render::MeshData m;
  try {
    m = mxr::render::parse_obj(text, "fuzz.obj");
  } catch (const mxr::Error& e) {
    FUZZ_CHECK(std::string(e.what()).find("fuzz.obj") != std::string::npos, std::string("does not name the file: ") + e.what());
    return 0;
  }
  FUZZ_CHECK(!m.indices.empty() && m.indices.size() % 3 == 0, "mesh: whole triangles");
  for (std::uint32_t i : m.indices) FUZZ_CHECK(i < m.vertices.size(), "mesh: an index out of range");
  for (const auto& v : m.vertices)
    for (int k = 0; k < 3; ++k)
      FUZZ_CHECK(std::isfinite(v.position[k]) && std::isfinite(v.normal[k]), "mesh: a position or normal that is not finite");
  return 0;
}
