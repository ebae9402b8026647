// render.scene: the thesis's Graphics object (3.6, 4.4, 5.6) as a node. Draws the video
// as background, the scene's virtual objects (nodes/scene.hpp) at their markers' poses,
// as interact.collision's state says they are this frame (turned, recoloured, shown or
// hidden by the reactions, highlighted while touched), the hand spheres and the blob
// boxes, in one or two eyes, and sends the read-back frame on `image`.
//
// Runs in a main_thread partition: open() makes the OpenGL context (headless EGL, or a
// GLFW window with window=true) and the runtime calls open(), process() and close() on
// the thread that called run(), so every GL call happens on that one thread (process()
// refuses any other). With a window, closing it or pressing Esc asks to end the stream.
//
// Inputs (all optional; the Seq ones fire the node together, rig is the newest seen):
//   video        image.bgr8  the (left) camera frame, background of eye 1
//   video_right  image.bgr8  the right camera frame, background of eye 2 (else video)
//   markers      markers     poses that carry the scene's objects
//   spheres      spheres3d   hand spheres, drawn see-through
//   blobs        blobs2d     boxes drawn in eye 1's pixels
//   state        scene_state the objects as interact.collision left them this frame (the
//                            same scene); without it they are drawn at rest on `markers`
//   rig          rig         (Latest) the rectified pair P1, P2: each eye gets its own
//                            camera (5.6.2); else the camera params (camera_model.hpp)
// Outputs:
//   image        image.bgr8  the frame: eye_size, or both eyes side by side / top-bottom
// Params: width, height, camera or fx, fy, cx, cy (when no rig), near, far, stereo
//   (mono | side_by_side | top_bottom | anaglyph | quad_buffer), interaxial, screen_depth
//   (off-axis stereo without a rig, 2.6.2), scene (a file or inline), window, title,
//   background, hand_colour, hand_alpha, blob_colour, read_back.
//
//   {"id": "render", "type": "render.scene", "partition": "main",
//    "params": {"fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5,
//               "scene": [{"name": "box", "shape": "cube", "marker": 0,
//                          "offset": [0, 0, -0.025], "half": 0.025}]}}
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <thread>
#include <vector>

#include "nodes/mat_pool.hpp"
#include "nodes/scene.hpp"
#include "nodes/types.hpp"
#include "render/camera.hpp"
#include "render/renderer.hpp"
#include "runtime/node.hpp"

namespace mxr::render {

class GlContext;

class RenderScene : public NodeBase<RenderScene> {
 public:
  using Camera = CameraParams<RenderScene>;
  static inline const Param<int> kWidth{"width"}, kHeight{"height"};
  static inline const Param<double> kNear{"near"}, kFar{"far"}, kInteraxial{"interaxial"},
      kScreenDepth{"screen_depth"}, kHandAlpha{"hand_alpha"};
  static inline const Param<std::string> kStereo{"stereo"}, kTitle{"title"};
  static inline const Param<json> kScene{"scene"};
  static inline const Param<bool> kWindow{"window"}, kReadBack{"read_back"};
  static inline const Param<std::vector<double>> kBackground{"background"}, kHandColour{"hand_colour"},
      kBlobColour{"blob_colour"};
  static constexpr In<cv::Mat> kVideo{0, "video"};
  static constexpr In<cv::Mat> kVideoRight{1, "video_right"};
  static constexpr In<Markers> kMarkers{2, "markers"};
  static constexpr In<Spheres3d> kSpheres{3, "spheres"};
  static constexpr In<Blobs2d> kBlobs{4, "blobs"};
  static constexpr In<SceneState> kState{5, "state"};
  static constexpr In<Rig> kRig{6, "rig"};
  static constexpr Out<cv::Mat> kImage{0, "image"};

  static NodeSpec spec();
  // The renderer's options as a node's validated params give them.
  static RenderOptions options(const Params& params);
  RenderScene();
  ~RenderScene() override;

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;
  void close(Context& ctx) override;

 private:
  const std::array<EyeCamera, 2>& eyes_for(const Packet* rig);
  void check_same_scene(const SceneState& state) const;

  // The context is declared first so it outlives the renderer's GL objects.
  std::unique_ptr<GlContext> context_;
  std::unique_ptr<Renderer> renderer_;
  bool read_back_ = true;
  bool closed_window_ = false;
  std::thread::id gl_thread_;  // where open() made the context current
  CameraInput camera_;
  std::array<EyeCamera, 2> eyes_;
  Packet rig_;  // the rig packet eyes_ came from (held, so a new one is a new address)
  SceneState own_state_;  // placed here when no state input is connected
  MatPool pool_;  // read-back frames, reused once downstream lets go of them
};

}  // namespace mxr::render
