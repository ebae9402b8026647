#include "render/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <glm/gtc/constants.hpp>
#include <tiny_obj_loader.h>

#include "runtime/error.hpp"

namespace mxr::render {

namespace {

const glm::vec3 kWhite{1.0f};

// Flat-shaded triangle: the shader lights both sides, so winding does not matter.
void add_triangle(MeshData& m, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 colour) {
  const glm::vec3 cross = glm::cross(b - a, c - a);
  if (glm::length(cross) == 0.0f) return;  // degenerate: no area, no normal
  const glm::vec3 n = glm::normalize(cross);
  const auto base = static_cast<std::uint32_t>(m.vertices.size());
  m.vertices.push_back({a, n, colour});
  m.vertices.push_back({b, n, colour});
  m.vertices.push_back({c, n, colour});
  m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
}

void add_quad(MeshData& m, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, glm::vec3 colour) {
  add_triangle(m, a, b, c, colour);
  add_triangle(m, a, c, d, colour);
}

void add_box(MeshData& m, glm::vec3 lo, glm::vec3 hi, glm::vec3 colour) {
  const glm::vec3 p[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z},
                          {lo.x, hi.y, lo.z}, {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z},
                          {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
  add_quad(m, p[0], p[1], p[2], p[3], colour);  // z = lo
  add_quad(m, p[4], p[5], p[6], p[7], colour);  // z = hi
  add_quad(m, p[0], p[1], p[5], p[4], colour);  // y = lo
  add_quad(m, p[3], p[2], p[6], p[7], colour);  // y = hi
  add_quad(m, p[0], p[3], p[7], p[4], colour);  // x = lo
  add_quad(m, p[1], p[2], p[6], p[5], colour);  // x = hi
}

}  // namespace

MeshData make_cube() {
  MeshData m;
  add_box(m, glm::vec3(-0.5f), glm::vec3(0.5f), kWhite);
  return m;
}

MeshData make_sphere(int stacks, int slices) {
  MeshData m;
  const float pi = glm::pi<float>();
  for (int i = 0; i <= stacks; ++i) {
    const float theta = pi * static_cast<float>(i) / static_cast<float>(stacks);
    for (int j = 0; j <= slices; ++j) {
      const float phi = 2 * pi * static_cast<float>(j) / static_cast<float>(slices);
      const glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta),
                        std::sin(theta) * std::sin(phi));
      m.vertices.push_back({0.5f * n, n, kWhite});
    }
  }
  const auto row = static_cast<std::uint32_t>(slices + 1);
  for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(stacks); ++i)
    for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(slices); ++j) {
      const std::uint32_t a = i * row + j, b = a + row;
      m.indices.insert(m.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  return m;
}

MeshData make_arrow() {
  MeshData m;
  add_box(m, {-0.5f, -0.2f, -0.2f}, {0.1f, 0.2f, 0.2f}, kWhite);
  const glm::vec3 tip{0.5f, 0, 0};
  const glm::vec3 b[4] = {{0.1f, -0.5f, -0.5f}, {0.1f, 0.5f, -0.5f},
                          {0.1f, 0.5f, 0.5f}, {0.1f, -0.5f, 0.5f}};
  for (int i = 0; i < 4; ++i) add_triangle(m, b[i], b[(i + 1) % 4], tip, kWhite);
  add_quad(m, b[0], b[1], b[2], b[3], kWhite);
  return m;
}

MeshData make_plane() {
  MeshData m;
  add_quad(m, {-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0.5f, 0.5f, 0}, {-0.5f, 0.5f, 0}, kWhite);
  for (auto& v : m.vertices) v.normal = {0, 0, -1};
  return m;
}

MeshData make_axes() {
  MeshData m;
  const float t = 0.02f;
  add_box(m, {0, -t, -t}, {1, t, t}, {1, 0, 0});
  add_box(m, {-t, 0, -t}, {t, 1, t}, {0, 1, 0});
  add_box(m, {-t, -t, 0}, {t, t, 1}, {0, 0, 1});
  return m;
}

MeshData parse_obj(const std::string& text, const std::string& name) {
  // No triangulation in tinyobjloader: its triangulation reads vertices at the face's
  // indices before checking them (a heap overread on a hostile file). Faces are checked
  // here, then split as fans from their first corner (exact for the convex faces OBJ
  // exporters write). An empty .mtl text: a `mtllib` line opens no other file.
  tinyobj::ObjReaderConfig config;
  config.triangulate = false;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromString(text, "", config))
    throw Error("mesh \"" + name + "\": " +
                (reader.Error().empty() ? std::string("cannot be parsed") : reader.Error()));
  const auto& attrib = reader.GetAttrib();
  const auto nv = static_cast<int>(attrib.vertices.size() / 3), nn = static_cast<int>(attrib.normals.size() / 3);
  for (const float x : attrib.vertices)
    if (!std::isfinite(x)) throw Error("mesh \"" + name + "\": a vertex coordinate is not a finite number");
  for (const float x : attrib.normals)
    if (!std::isfinite(x)) throw Error("mesh \"" + name + "\": a normal is not a finite number");
  auto corner = [&](const tinyobj::index_t& ix, std::size_t face) -> Vertex {
    const auto where = [&] { return "mesh \"" + name + "\": face " + std::to_string(face + 1) + " refers to "; };
    if (ix.vertex_index < 0 || ix.vertex_index >= nv)
      throw Error(where() + "vertex " + std::to_string(ix.vertex_index + 1) + ", but the file has " + std::to_string(nv));
    if (ix.normal_index >= nn)  // -1: none given
      throw Error(where() + "normal " + std::to_string(ix.normal_index + 1) + ", but the file has " + std::to_string(nn));
    const float* p = &attrib.vertices[3 * static_cast<std::size_t>(ix.vertex_index)];
    Vertex v{{p[0], p[1], p[2]}, glm::vec3(0.0f), kWhite};
    if (ix.normal_index >= 0) {
      const float* n = &attrib.normals[3 * static_cast<std::size_t>(ix.normal_index)];
      v.normal = {n[0], n[1], n[2]};
    }
    return v;
  };
  MeshData m;
  std::size_t faces = 0;
  for (const auto& shape : reader.GetShapes()) {
    const auto& idx = shape.mesh.indices;
    std::size_t first = 0;
    for (const unsigned char count : shape.mesh.num_face_vertices) {
      // tinyobjloader counts a face's corners in a byte: more than 255 wrap.
      if (count < 3 || first + count > idx.size())
        throw Error("mesh \"" + name + "\": face " + std::to_string(faces + 1) + " has more than 255 corners");
      for (std::size_t k = 1; k + 1 < count; ++k) {
        const Vertex a = corner(idx[first], faces), b = corner(idx[first + k], faces),
                     c = corner(idx[first + k + 1], faces);
        const bool normals = idx[first].normal_index >= 0 && idx[first + k].normal_index >= 0 &&
                             idx[first + k + 1].normal_index >= 0;
        if (!normals) {
          add_triangle(m, a.position, b.position, c.position, kWhite);
          continue;
        }
        const auto base = static_cast<std::uint32_t>(m.vertices.size());
        m.vertices.insert(m.vertices.end(), {a, b, c});
        m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
      }
      first += count;
      ++faces;
    }
    if (first != idx.size())
      throw Error("mesh \"" + name + "\": face " + std::to_string(faces + 1) + " has more than 255 corners");
  }
  if (m.indices.empty()) throw Error("mesh \"" + name + "\": holds no triangles");
  return m;
}

MeshData load_obj(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("mesh \"" + path + "\": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_obj(text.str(), path);
}

namespace {

// p -> scale * (p - centre); normals follow the inverse transpose of the scale.
void transform(MeshData& m, glm::vec3 centre, glm::vec3 scale) {
  for (auto& v : m.vertices) {
    v.position = scale * (v.position - centre);
    v.normal = glm::normalize(v.normal / scale);
  }
}

}  // namespace

MeshData mesh_for(const SceneObject& object) {
  const glm::vec3 box(2 * static_cast<float>(object.half[0]), 2 * static_cast<float>(object.half[1]),
                      2 * static_cast<float>(object.half[2]));
  MeshData m;
  switch (object.shape) {
    case SceneShape::Box:
    case SceneShape::Cube: m = make_cube(); break;
    case SceneShape::Sphere: m = make_sphere(); break;
    case SceneShape::Arrow: m = make_arrow(); break;
    case SceneShape::Plane:
      m = make_plane();
      transform(m, glm::vec3(0.0f), {box.x, box.y, 1.0f});
      return m;
    case SceneShape::Axes:
      m = make_axes();
      transform(m, glm::vec3(0.0f), glm::vec3(static_cast<float>(object.length)));
      return m;
    case SceneShape::Mesh: {
      m = load_obj(object.mesh);
      glm::vec3 lo(1e30f), hi(-1e30f);
      for (const auto& v : m.vertices) {
        lo = glm::min(lo, v.position);
        hi = glm::max(hi, v.position);
      }
      float s = 1e30f;
      for (int k = 0; k < 3; ++k)
        if (hi[k] > lo[k]) s = std::min(s, box[k] / (hi[k] - lo[k]));
      transform(m, 0.5f * (lo + hi), glm::vec3(s));
      return m;
    }
  }
  transform(m, glm::vec3(0.0f), box);
  return m;
}

}  // namespace mxr::render
