#include "render/renderer.hpp"

#include <cstddef>
#include <cstdio>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <opencv2/imgproc.hpp>

#include "render/gl.hpp"
#include "runtime/error.hpp"

namespace mxr::render {

namespace {

// Eye space is the OpenCV camera frame (camera.hpp); lighting happens there. The shader
// lights both sides of a face (flipping the normal towards the eye), so meshes need no
// consistent winding and the y-down eye space needs no glFrontFace games.
const char* kMeshVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_colour;
uniform mat4 u_mvp;
uniform mat4 u_model_view;
uniform mat3 u_normal;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_colour;
void main() {
  v_position = (u_model_view * vec4(a_position, 1.0)).xyz;
  v_normal = u_normal * a_normal;
  v_colour = a_colour;
  gl_Position = u_mvp * vec4(a_position, 1.0);
}
)";

// Ambient plus one directional white light from above the camera (the thesis's default
// scene set-up, 3.6). In the camera frame y is down and -z points back at the camera.
const char* kMeshFragment = R"(#version 330 core
in vec3 v_position;
in vec3 v_normal;
in vec3 v_colour;
uniform vec3 u_colour;
uniform float u_alpha;
uniform bool u_lit;
out vec4 o_colour;
const vec3 kToLight = normalize(vec3(0.3, -0.6, -1.0));
void main() {
  vec3 c = u_colour * v_colour;
  if (u_lit) {
    vec3 n = normalize(v_normal);
    if (dot(n, -v_position) < 0.0) n = -n;
    c *= 0.35 + 0.65 * max(dot(n, kToLight), 0.0);
  }
  o_colour = vec4(c, u_alpha);
}
)";

// Anaglyph's background: one triangle covering the viewport, each fragment fetching its own
// video texel (no filtering, no half-pixel offsets), as a blit ignores the colour mask.
const char* kVideoVertex = R"(#version 330 core
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

const char* kVideoFragment = R"(#version 330 core
uniform sampler2D u_video;
uniform ivec2 u_origin;
out vec4 o_colour;
void main() {
  o_colour = vec4(texelFetch(u_video, ivec2(gl_FragCoord.xy) - u_origin, 0).rgb, 1.0);
}
)";

GLuint compile(GLenum kind, const char* source) {
  GLuint shader = glCreateShader(kind);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw Error(std::string("render: shader does not compile: ") + log);
  }
  return shader;
}

GLuint link(const char* vertex, const char* fragment) {
  GLuint vs = compile(GL_VERTEX_SHADER, vertex), fs = compile(GL_FRAGMENT_SHADER, fragment);
  GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetProgramInfoLog(program, sizeof log, nullptr, log);
    glDeleteProgram(program);
    throw Error(std::string("render: shaders do not link: ") + log);
  }
  return program;
}

void check_gl(const char* when) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return;
  char code[16];
  std::snprintf(code, sizeof code, "0x%04X", e);
  throw Error(std::string("render: OpenGL error ") + code + " " + when);
}

void scissored_viewport(const cv::Rect& r) {
  glViewport(r.x, r.y, r.width, r.height);
  glScissor(r.x, r.y, r.width, r.height);
}

}  // namespace

const std::vector<std::string>& stereo_mode_names() {
  static const std::vector<std::string> names = {"mono", "side_by_side", "top_bottom",
                                                 "anaglyph", "quad_buffer"};
  return names;
}

StereoMode parse_stereo_mode(const std::string& name) {
  const auto& names = stereo_mode_names();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<StereoMode>(i);
  throw Error("stereo: unknown mode \"" + name + "\"");
}

int eye_count(StereoMode mode) { return mode == StereoMode::Mono ? 1 : 2; }

cv::Size output_size(StereoMode mode, cv::Size eye) {
  switch (mode) {
    case StereoMode::SideBySide:
    case StereoMode::QuadBuffer: return {2 * eye.width, eye.height};
    case StereoMode::TopBottom: return {eye.width, 2 * eye.height};
    case StereoMode::Mono:
    case StereoMode::Anaglyph: break;
  }
  return eye;
}

cv::Rect eye_rect(StereoMode mode, cv::Size eye, int eye_index) {
  switch (mode) {
    case StereoMode::SideBySide:
    case StereoMode::QuadBuffer: return {eye_index * eye.width, 0, eye.width, eye.height};
    case StereoMode::TopBottom: return {0, eye_index * eye.height, eye.width, eye.height};
    case StereoMode::Mono:
    case StereoMode::Anaglyph: break;
  }
  return {0, 0, eye.width, eye.height};
}

Renderer::Renderer(RenderOptions options, std::shared_ptr<const Scene> scene)
    : options_(options), scene_(std::move(scene)) {
  mesh_program_ = link(kMeshVertex, kMeshFragment);
  u_mvp_ = glGetUniformLocation(mesh_program_, "u_mvp");
  u_model_view_ = glGetUniformLocation(mesh_program_, "u_model_view");
  u_normal_ = glGetUniformLocation(mesh_program_, "u_normal");
  u_colour_ = glGetUniformLocation(mesh_program_, "u_colour");
  u_alpha_ = glGetUniformLocation(mesh_program_, "u_alpha");
  u_lit_ = glGetUniformLocation(mesh_program_, "u_lit");
  video_program_ = link(kVideoVertex, kVideoFragment);
  u_video_ = glGetUniformLocation(video_program_, "u_video");
  u_origin_ = glGetUniformLocation(video_program_, "u_origin");
  glGenVertexArrays(1, &empty_vao_);

  // One mesh per object, in its own metres; a unit sphere for the hands, a unit plane
  // for the blob boxes.
  for (const auto& object : scene_->objects) {
    meshes_.push_back(upload_mesh(mesh_for(object)));
    scene_mesh_.push_back(static_cast<int>(meshes_.size()) - 1);
  }
  meshes_.push_back(upload_mesh(make_sphere()));
  sphere_mesh_ = static_cast<int>(meshes_.size()) - 1;
  meshes_.push_back(upload_mesh(make_plane()));
  plane_mesh_ = static_cast<int>(meshes_.size()) - 1;

  const cv::Size eye = options_.eye_size;
  for (int i = 0; i < eye_count(options_.mode); ++i) {
    glGenTextures(1, &video_tex_[i]);
    glBindTexture(GL_TEXTURE_2D, video_tex_[i]);
    // RGBA8, the framebuffer's format, so that the blit in draw_eye is a plain copy.
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, eye.width, eye.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                 nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
    glGenFramebuffers(1, &video_fbo_[i]);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, video_fbo_[i]);
    glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, video_tex_[i], 0);
  }

  const cv::Size out = output_size();
  video_rgba_.create(eye, CV_8UC4);
  frame_rgba_.create(out, CV_8UC4);
  glGenRenderbuffers(1, &colour_rb_);
  glBindRenderbuffer(GL_RENDERBUFFER, colour_rb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, out.width, out.height);
  glGenRenderbuffers(1, &depth_rb_);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_rb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, out.width, out.height);
  glGenFramebuffers(1, &fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_rb_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw Error("render: framebuffer of " + std::to_string(out.width) + "x" +
                std::to_string(out.height) + " is incomplete");
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  check_gl("while setting up the renderer");
}

Renderer::~Renderer() {
  for (auto& m : meshes_) {
    glDeleteBuffers(1, &m.vbo);
    glDeleteBuffers(1, &m.ibo);
    glDeleteVertexArrays(1, &m.vao);
  }
  glDeleteFramebuffers(2, video_fbo_.data());
  glDeleteTextures(2, video_tex_.data());
  glDeleteFramebuffers(1, &fbo_);
  glDeleteRenderbuffers(1, &colour_rb_);
  glDeleteRenderbuffers(1, &depth_rb_);
  glDeleteVertexArrays(1, &empty_vao_);
  glDeleteProgram(mesh_program_);
  glDeleteProgram(video_program_);
}

Renderer::Mesh Renderer::upload_mesh(const MeshData& data) {
  Mesh m;
  m.count = static_cast<int>(data.indices.size());
  glGenVertexArrays(1, &m.vao);
  glBindVertexArray(m.vao);
  glGenBuffers(1, &m.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, m.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.vertices.size() * sizeof(Vertex)),
               data.vertices.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &m.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(data.indices.size() * sizeof(std::uint32_t)),
               data.indices.data(), GL_STATIC_DRAW);
  const auto stride = static_cast<GLsizei>(sizeof(Vertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<void*>(offsetof(Vertex, position)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<void*>(offsetof(Vertex, normal)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<void*>(offsetof(Vertex, colour)));
  glBindVertexArray(0);
  return m;
}

void Renderer::upload(int eye, const cv::Mat& bgr) {
  const cv::Size size = options_.eye_size;
  if (bgr.type() != CV_8UC3 || bgr.size() != size)
    throw Error("render: video must be " + std::to_string(size.width) + "x" +
                std::to_string(size.height) + " 8-bit BGR (params width, height), got " +
                std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " with " +
                std::to_string(bgr.channels()) + " channel(s)");
  // The texture's own layout: a software renderer (llvmpipe) then copies rows, where it
  // converts BGR pixel by pixel (0.58 vs 0.05 ms at VGA); cvtColor's SIMD costs 0.07 ms.
  cv::cvtColor(bgr, video_rgba_, cv::COLOR_BGR2RGBA);
  glBindTexture(GL_TEXTURE_2D, video_tex_[eye]);
  // Row 0 of the texture is the image's top row: the same order as the framebuffer.
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, size.width, size.height, GL_RGBA, GL_UNSIGNED_BYTE,
                  video_rgba_.data);
}

void Renderer::draw_mesh(const Mesh& mesh, const glm::dmat4& projection,
                         const glm::dmat4& model_view, glm::vec3 colour, float alpha, bool lit) {
  const glm::mat4 mvp(projection * model_view), mv(model_view);
  const glm::mat3 normal(glm::transpose(glm::inverse(glm::dmat3(model_view))));
  glUniformMatrix4fv(u_mvp_, 1, GL_FALSE, glm::value_ptr(mvp));
  glUniformMatrix4fv(u_model_view_, 1, GL_FALSE, glm::value_ptr(mv));
  glUniformMatrix3fv(u_normal_, 1, GL_FALSE, glm::value_ptr(normal));
  glUniform3fv(u_colour_, 1, glm::value_ptr(colour));
  glUniform1f(u_alpha_, alpha);
  glUniform1i(u_lit_, lit ? 1 : 0);
  glBindVertexArray(mesh.vao);
  glDrawElements(GL_TRIANGLES, mesh.count, GL_UNSIGNED_INT, nullptr);
}

void Renderer::draw_eye(const FrameState& frame, int eye) {
  const cv::Rect rect = eye_rect(options_.mode, options_.eye_size, eye);
  scissored_viewport(rect);
  const glm::vec3 bg = options_.background;
  glClearColor(bg.r, bg.g, bg.b, 1.0f);
  const int video = frame.video[eye];
  // The video goes in by a blit where it can: a copy, where drawing it costs a software
  // renderer (llvmpipe) a fragment per pixel, doubling the frame's CPU (bench_render BM_Frame).
  const bool blit = video >= 0 && options_.mode != StereoMode::Anaglyph;
  glClear(blit ? GL_DEPTH_BUFFER_BIT : GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  if (blit) {
    const cv::Size size = options_.eye_size;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, video_fbo_[video]);
    glBlitFramebuffer(0, 0, size.width, size.height, rect.x, rect.y, rect.x + size.width,
                      rect.y + size.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  } else if (video >= 0) {  // anaglyph: drawn, under the eye's colour mask
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    glUseProgram(video_program_);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, video_tex_[video]);
    glUniform1i(u_video_, 0);
    glUniform2i(u_origin_, rect.x, rect.y);
    glBindVertexArray(empty_vao_);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }

  const EyeCamera& camera = frame.eyes[eye];
  const glm::dmat4 projection = projection_from_K(camera.camera, options_.near, options_.far);
  glUseProgram(mesh_program_);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  for (std::size_t i = 0; frame.scene != nullptr && i < scene_->objects.size(); ++i) {
    const ObjectState& s = frame.scene->objects[i];
    if (!s.seen || !s.visible) continue;  // its marker is not seen, or a reaction hides it
    draw_mesh(meshes_[scene_mesh_[i]], projection, camera.from_reference * rigid(s.rotation, s.position),
              glm::vec3(s.colour[0], s.colour[1], s.colour[2]), 1.0f, scene_->objects[i].lit);
  }

  // Hand spheres last, see-through over the scene (thesis figure 5.17). A depth-only pass
  // first, so the blend pass keeps only each sphere's nearest surface (no double layer
  // where its back shows through its front).
  if (frame.spheres != nullptr && !frame.spheres->empty()) {
    GLboolean mask[4];
    glGetBooleanv(GL_COLOR_WRITEMASK, mask);
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 0) {
        glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
      } else {
        glColorMask(mask[0], mask[1], mask[2], mask[3]);
        glDepthFunc(GL_LEQUAL);
        glDepthMask(GL_FALSE);
        glEnable(GL_BLEND);
        glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      }
      for (const auto& s : *frame.spheres) {
        const glm::dvec3 c(s.centre.x, s.centre.y, s.centre.z);
        const glm::dmat4 model =
            glm::scale(glm::translate(glm::dmat4(1.0), c), glm::dvec3(2 * s.radius));
        draw_mesh(meshes_[sphere_mesh_], projection, camera.from_reference * model,
                  options_.hand_colour, options_.hand_alpha, true);
      }
    }
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }

  // Blob boxes in the first eye's pixels: four 2-px bars inside each bbox.
  if (eye == 0 && frame.blobs != nullptr) {
    glDisable(GL_DEPTH_TEST);
    const glm::dmat4 pixels = projection_from_pixels(rect.width, rect.height);
    const double t = 2;
    for (const auto& b : *frame.blobs) {
      const double x0 = b.bbox.x - 0.5, y0 = b.bbox.y - 0.5;
      const double w = b.bbox.width, h = b.bbox.height;
      const std::array<glm::dvec4, 4> bars = {glm::dvec4{x0, y0, w, t}, glm::dvec4{x0, y0 + h - t, w, t},
                                              glm::dvec4{x0, y0, t, h}, glm::dvec4{x0 + w - t, y0, t, h}};
      for (const auto& bar : bars) {
        glm::dmat4 model = glm::translate(glm::dmat4(1.0),
                                          glm::dvec3(bar.x + bar.z / 2, bar.y + bar.w / 2, 0));
        model = glm::scale(model, glm::dvec3(bar.z, bar.w, 1));
        draw_mesh(meshes_[plane_mesh_], pixels, model, options_.blob_colour, 1.0f, false);
      }
    }
  }
}

void Renderer::draw(const FrameState& frame) {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glEnable(GL_SCISSOR_TEST);
  for (int eye = 0; eye < eye_count(options_.mode); ++eye) {
    // Red-cyan anaglyph: the left eye writes red only, the right eye green and blue.
    if (options_.mode == StereoMode::Anaglyph)
      glColorMask(eye == 0, eye == 1, eye == 1, GL_TRUE);
    draw_eye(frame, eye);
  }
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDisable(GL_SCISSOR_TEST);
  glBindVertexArray(0);
  check_gl("while drawing a frame");
}

void Renderer::read_back(cv::Mat& bgr) {
  const cv::Size out = output_size();
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  // RGBA, as for upload(): 0.03 ms against 0.35 ms for GL_BGR on llvmpipe.
  glReadPixels(0, 0, out.width, out.height, GL_RGBA, GL_UNSIGNED_BYTE, frame_rgba_.data);
  check_gl("while reading the frame back");
  cv::cvtColor(frame_rgba_, bgr, cv::COLOR_RGBA2BGR);  // (re)allocates bgr only if it does not fit
}

void Renderer::blit_to_window(cv::Size win) {
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  const bool quad = options_.mode == StereoMode::QuadBuffer;
  const int buffers = quad ? 2 : 1;
  const cv::Size shown = quad ? options_.eye_size : output_size();
  const cv::Rect dst = letterbox(shown, win);
  // Window y runs up; the framebuffer holds the top row first, so the blit flips.
  const int y_bottom = win.height - (dst.y + dst.height);
  for (int b = 0; b < buffers; ++b) {
    glDrawBuffer(quad ? (b == 0 ? GL_BACK_LEFT : GL_BACK_RIGHT) : GL_BACK);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    const cv::Rect src = quad ? eye_rect(options_.mode, options_.eye_size, b)
                              : cv::Rect({0, 0}, output_size());
    glBlitFramebuffer(src.x, src.y, src.x + src.width, src.y + src.height, dst.x,
                      y_bottom + dst.height, dst.x + dst.width, y_bottom, GL_COLOR_BUFFER_BIT,
                      GL_LINEAR);
  }
  check_gl("while showing the frame");
}

void Renderer::finish() { glFinish(); }

}  // namespace mxr::render
