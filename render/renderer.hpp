// The renderer behind render.scene (thesis 3.6 Graphics, 4.4 stereoscopic display):
// video as background, virtual objects at marker poses, hand spheres, 2D blob boxes,
// one or two eyes laid out in one framebuffer object, read back as a BGR image.
//
// Everything sized is made once in the constructor: the framebuffer, one persistent
// video texture per eye (frames go in with glTexSubImage2D, and out by a blit), the RGBA
// images pixels pass through on their way in and out, the meshes. A frame then allocates
// nothing. Needs a current OpenGL 3.3 core context (GlContext).
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "nodes/types.hpp"
#include "render/camera.hpp"
#include "render/mesh.hpp"
#include "nodes/scene.hpp"

namespace mxr::render {

enum class StereoMode { Mono, SideBySide, TopBottom, Anaglyph, QuadBuffer };

const std::vector<std::string>& stereo_mode_names();  // in StereoMode order
StereoMode parse_stereo_mode(const std::string& name);
int eye_count(StereoMode mode);
cv::Size output_size(StereoMode mode, cv::Size eye);
// Where an eye goes in the output image (row 0 at the top). Anaglyph eyes share it;
// quad_buffer lays the eyes side by side and shows each on its own back buffer.
cv::Rect eye_rect(StereoMode mode, cv::Size eye, int eye_index);

struct RenderOptions {
  cv::Size eye_size{640, 480};
  StereoMode mode = StereoMode::Mono;
  double near = 0.01, far = 100;  // metres
  glm::vec3 background{0.0f};     // where no video is
  glm::vec3 hand_colour{0.2f, 0.6f, 1.0f};
  float hand_alpha = 0.5f;
  glm::vec3 blob_colour{0.0f, 1.0f, 0.0f};
};

// What one frame shows. Pointers may be null (input absent).
struct FrameState {
  std::array<EyeCamera, 2> eyes;
  // Per eye, the texture (eye index given to upload()) holding its video; -1: none.
  std::array<int, 2> video{-1, -1};
  const SceneState* scene = nullptr;       // the placed objects (camera-1 frame)
  const Spheres3d* spheres = nullptr;      // camera-1 frame
  const Blobs2d* blobs = nullptr;          // pixels of the first eye's image
};

class Renderer {
 public:
  Renderer(RenderOptions options, std::shared_ptr<const Scene> scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const RenderOptions& options() const { return options_; }
  const Scene& scene() const { return *scene_; }
  cv::Size output_size() const { return render::output_size(options_.mode, options_.eye_size); }

  // Copies a CV_8UC3 frame of eye_size into an eye's texture.
  void upload(int eye, const cv::Mat& bgr);
  void draw(const FrameState& frame);
  // The framebuffer into `bgr`, (re)allocated to output_size() CV_8UC3 only if it is not.
  void read_back(cv::Mat& bgr);
  // Draws the framebuffer into the current window's back buffer (`window` pixels),
  // letterboxed, each eye on its own back buffer in quad_buffer mode. The caller swaps.
  void blit_to_window(cv::Size window);
  void finish();  // waits for the GPU (benchmarks time stages with it)

 private:
  struct Mesh {
    unsigned vao = 0, vbo = 0, ibo = 0;
    int count = 0;
  };
  Mesh upload_mesh(const MeshData& data);
  void draw_eye(const FrameState& frame, int eye);
  void draw_mesh(const Mesh& mesh, const glm::dmat4& projection, const glm::dmat4& model_view,
                 glm::vec3 colour, float alpha, bool lit);

  RenderOptions options_;
  std::shared_ptr<const Scene> scene_;
  std::vector<int> scene_mesh_;  // per object: index into meshes_
  std::vector<Mesh> meshes_;
  int sphere_mesh_ = -1, plane_mesh_ = -1;
  unsigned mesh_program_ = 0, video_program_ = 0, empty_vao_ = 0;
  int u_mvp_ = -1, u_model_view_ = -1, u_normal_ = -1, u_colour_ = -1, u_alpha_ = -1, u_lit_ = -1;
  int u_video_ = -1, u_origin_ = -1;
  std::array<unsigned, 2> video_tex_{0, 0}, video_fbo_{0, 0};  // video_fbo_: to blit from
  unsigned fbo_ = 0, colour_rb_ = 0, depth_rb_ = 0;
  cv::Mat video_rgba_, frame_rgba_;  // upload's and read_back's pixels, RGBA as the GL keeps them
};

}  // namespace mxr::render
