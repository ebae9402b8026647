#include "render/mesh.hpp"

#include <cmath>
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
  add_box(m, {-0.5f, -0.1f, -0.1f}, {0.1f, 0.1f, 0.1f}, kWhite);
  const glm::vec3 tip{0.5f, 0, 0};
  const glm::vec3 b[4] = {{0.1f, -0.25f, -0.25f}, {0.1f, 0.25f, -0.25f},
                          {0.1f, 0.25f, 0.25f}, {0.1f, -0.25f, 0.25f}};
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

MeshData load_obj(const std::string& path) {
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, config))
    throw Error("mesh \"" + path + "\": " +
                (reader.Error().empty() ? std::string("cannot be read") : reader.Error()));
  const auto& attrib = reader.GetAttrib();
  MeshData m;
  for (const auto& shape : reader.GetShapes()) {
    const auto& idx = shape.mesh.indices;
    for (std::size_t i = 0; i + 2 < idx.size(); i += 3) {
      glm::vec3 p[3], n[3] = {glm::vec3(0.0f), glm::vec3(0.0f), glm::vec3(0.0f)};
      bool has_normals = true;
      for (int k = 0; k < 3; ++k) {
        const auto& ix = idx[i + k];
        p[k] = {attrib.vertices[3 * ix.vertex_index], attrib.vertices[3 * ix.vertex_index + 1],
                attrib.vertices[3 * ix.vertex_index + 2]};
        if (ix.normal_index < 0) {
          has_normals = false;
        } else {
          n[k] = {attrib.normals[3 * ix.normal_index], attrib.normals[3 * ix.normal_index + 1],
                  attrib.normals[3 * ix.normal_index + 2]};
        }
      }
      if (!has_normals) {
        add_triangle(m, p[0], p[1], p[2], kWhite);
        continue;
      }
      const auto base = static_cast<std::uint32_t>(m.vertices.size());
      for (int k = 0; k < 3; ++k) m.vertices.push_back({p[k], n[k], kWhite});
      m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
    }
  }
  if (m.indices.empty()) throw Error("mesh \"" + path + "\": holds no triangles");
  return m;
}

MeshData mesh_for(const SceneObject& object) {
  switch (object.shape) {
    case Shape::Cube: return make_cube();
    case Shape::Sphere: return make_sphere();
    case Shape::Arrow: return make_arrow();
    case Shape::Plane: return make_plane();
    case Shape::Axes: return make_axes();
    case Shape::Mesh: return load_obj(object.mesh);
  }
  throw Error("unknown shape");
}

}  // namespace mxr::render
