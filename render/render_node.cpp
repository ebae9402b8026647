#include "render/render_node.hpp"

#include "render/gl_context.hpp"
#include "render/renderer.hpp"

namespace mxr::render {

namespace {

std::string rgb_rule(const json& v) {
  if (v.size() != 3) return "must be [r, g, b] (got " + v.dump() + ")";
  for (const auto& c : v)
    if (c.get<double>() < 0 || c.get<double>() > 1)
      return "colour components are in 0..1 (got " + v.dump() + ")";
  return "";
}

glm::vec3 rgb(const std::vector<double>& v) {
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
}

}  // namespace

NodeSpec RenderScene::spec() {
  NodeSpec s("render.scene", "Draws video, virtual objects at marker poses and hand spheres, mono or stereo");
  s.optional_input(kVideo, "image.bgr8", "camera frame: background of the (left) eye")
      .optional_input(kVideoRight, "image.bgr8", "right camera frame: background of the right eye")
      .optional_input(kMarkers, "markers", "marker poses that carry the scene's objects")
      .optional_input(kSpheres, "spheres3d", "hand bounding spheres, drawn see-through")
      .optional_input(kBlobs, "blobs2d", "boxes drawn in the left eye's pixels")
      .optional_input(kState, "scene_state", "the objects this frame, from interact.collision")
      .latest_input(kRig, "rig", "stereo rig: each eye gets its own rectified camera (P1, P2)")
      .output(kImage, "image.bgr8", "the rendered frame, read back (both eyes in one image)")
      .param(kWidth, 640, "eye image width").range(16, 8192).unit("px")
      .param(kHeight, 480, "eye image height").range(16, 8192).unit("px")
      .param(kNear, 0.01, "near clipping depth").range(1e-6, {}).unit("m")
      .param(kFar, 100.0, "far clipping depth").range(1e-6, {}).unit("m")
      .rule(kFar, "near < far", [](const Params& p) {
        return p.get(kFar) > p.get(kNear) ? std::string()
                                          : "must be beyond near (got " + json(p.get(kFar)).dump() + " m, near is " +
                                                json(p.get(kNear)).dump() + " m)";
      })
      .param(kStereo, "mono", "eye layout")
      .choices(stereo_mode_names())
      .param(kInteraxial, 0.065,
             "off-axis stereo (no rig): distance B between the virtual eyes")
      .range(0, {}).unit("m")
      .param(kScreenDepth, 1.0,
             "off-axis stereo (no rig): depth S where parallax is 0")
      .range(1e-6, {}).unit("m")
      .param(kScene, json::array(),
             "scene file (relative to the graph file) or the objects inline (nodes/scene.hpp): the one "
             "interact.collision reads")
      .rule(kScene, "a valid scene", [](const Params& p) { return check_scene_param(p.get(kScene), p.base_dir()); })
      .param(kWindow, false, "show a window (GLFW); else render headless (EGL)")
      .param(kTitle, "mxr", "window title")
      .param(kBackground, {0, 0, 0}, "RGB 0..1 where no video is")
      .check(rgb_rule)
      .param(kHandColour, {0.2, 0.6, 1.0}, "RGB 0..1 of the hand spheres")
      .check(rgb_rule)
      .param(kHandAlpha, 0.5, "opacity of the hand spheres").range(0, 1)
      .param(kBlobColour, {0, 1, 0}, "RGB 0..1 of the blob boxes")
      .check(rgb_rule)
      .param(kReadBack, true, "read each frame back and send it on `image` (off: window only)")
      .rule(kReadBack, "a window, or read_back", [](const Params& p) {
        return p.get(kWindow) || p.get(kReadBack)
                   ? std::string()
                   : "window=false and read_back=false: the render would go nowhere; set one of them";
      })
      .rule(kStereo, "quad_buffer needs a window", [](const Params& p) {
        return p.get(kWindow) || parse_stereo_mode(p.get(kStereo)) != StereoMode::QuadBuffer
                   ? std::string()
                   : "'quad_buffer' needs a window with a quad-buffered (stereo) OpenGL context, and "
                     "headless rendering has none; use side_by_side, top_bottom or anaglyph";
      });
  return Camera::declare(s);
}

RenderScene::RenderScene() = default;
RenderScene::~RenderScene() = default;

RenderOptions RenderScene::options(const Params& params) {
  RenderOptions options;
  options.eye_size = {params.get(kWidth), params.get(kHeight)};
  options.mode = parse_stereo_mode(params.get(kStereo));
  options.near = params.get(kNear);
  options.far = params.get(kFar);
  options.background = rgb(params.get(kBackground));
  options.hand_colour = rgb(params.get(kHandColour));
  options.hand_alpha = static_cast<float>(params.get(kHandAlpha));
  options.blob_colour = rgb(params.get(kBlobColour));
  return options;
}

void RenderScene::open(const Params& params, OpenContext& ctx) {
  const RenderOptions options = RenderScene::options(params);
  camera_.open(Camera::read(params), ctx, kRig.index, true);
  read_back_ = params.get(kReadBack);
  const bool window = params.get(kWindow);

  auto scene = std::make_shared<const Scene>(load_scene(params.get(kScene), params.base_dir()));
  own_state_ = initial_state(scene);
  context_ = window ? GlContext::window(output_size(options.mode, options.eye_size),
                                        params.get(kTitle) + " (" + ctx.node_id() + ")",
                                        options.mode == StereoMode::QuadBuffer)
                    : GlContext::headless();
  renderer_ = std::make_unique<Renderer>(options, std::move(scene));
  gl_thread_ = std::this_thread::get_id();
  // Without a rig: the params' camera, or off-axis eyes around it (2.6.2).
  if (const CameraModel* fixed = camera_.fixed()) {
    CameraModel camera = *fixed;
    if (camera.size.area() > 0 && camera.size != options.eye_size)
      throw Error("the camera file is for " + std::to_string(camera.size.width) + "x" +
                  std::to_string(camera.size.height) + " images but the render's eye is " +
                  std::to_string(options.eye_size.width) + "x" +
                  std::to_string(options.eye_size.height) + " (params width, height)");
    camera.size = options.eye_size;
    const EyeCamera centre{camera, glm::dmat4(1.0)};
    eyes_ = eye_count(options.mode) == 2
                ? off_axis_eyes(camera, params.get(kInteraxial), params.get(kScreenDepth))
                : std::array<EyeCamera, 2>{centre, centre};
  }
}

const std::array<EyeCamera, 2>& RenderScene::eyes_for(const Packet* rig_packet) {
  camera_.get(rig_packet != nullptr ? &rig_packet->get<Rig>() : nullptr);  // checks one has come
  // The eyes change only with a new rig packet: worked out once per packet.
  if (rig_packet == nullptr || rig_packet->raw() == rig_.raw()) return eyes_;
  rig_ = *rig_packet;
  const Rig& rig = rig_.get<Rig>();
  const cv::Size eye = renderer_->options().eye_size;
  if (rig.image_size != eye)
    throw Error("rig is calibrated for " + std::to_string(rig.image_size.width) + "x" +
                std::to_string(rig.image_size.height) + " but the render's eye is " +
                std::to_string(eye.width) + "x" + std::to_string(eye.height) +
                " (params width, height)");
  if (eye_count(renderer_->options().mode) == 2) {
    eyes_ = rig_eyes(rig);
  } else {
    const EyeCamera left{rectified_left_camera(rig), glm::dmat4(1.0)};
    eyes_ = {left, left};
  }
  return eyes_;
}

void RenderScene::check_same_scene(const SceneState& state) const {
  const Scene& mine = renderer_->scene();
  bool same = state.scene != nullptr && state.scene->objects.size() == mine.objects.size() &&
              state.objects.size() == mine.objects.size();
  for (std::size_t i = 0; same && i < mine.objects.size(); ++i)
    same = state.scene->objects[i].name == mine.objects[i].name;
  if (!same)
    throw Error("the 'state' input comes from another scene than this node's 'scene' param: give "
                "render.scene and interact.collision the same scene file");
}

void RenderScene::process(Context& ctx) {
  if (std::this_thread::get_id() != gl_thread_)
    throw Error("render.scene must run in a partition with \"main_thread\": true (its OpenGL "
                "context is current on the thread that opened it, not on this pool thread)");
  if (closed_window_) return;
  if (context_->close_requested()) {
    // Window closed or Esc: end the stream. (The scheduler honours end_of_stream() from
    // sources only so far; until it does for other nodes, this node just stops drawing.)
    closed_window_ = true;
    ctx.end_of_stream();
    return;
  }

  FrameState frame;
  frame.eyes = eyes_for(ctx.packet(kRig.index));
  const cv::Mat* left = ctx.get(kVideo);
  const cv::Mat* right = ctx.get(kVideoRight);
  if (left != nullptr) {
    renderer_->upload(0, *left);
    frame.video = {0, 0};
  }
  if (right != nullptr && eye_count(renderer_->options().mode) == 2) {
    renderer_->upload(1, *right);
    frame.video[1] = 1;
  }
  frame.spheres = ctx.get(kSpheres);
  frame.blobs = ctx.get(kBlobs);
  if (const SceneState* state = ctx.get(kState)) {
    check_same_scene(*state);
    frame.scene = state;
  } else {
    static const Markers kNone;
    const Markers* markers = ctx.get(kMarkers);
    place_objects(markers != nullptr ? *markers : kNone, own_state_);
    frame.scene = &own_state_;
  }
  renderer_->draw(frame);
  if (context_->has_window()) {
    renderer_->blit_to_window(context_->framebuffer_size());
    context_->swap_and_poll();
  }
  if (read_back_) {
    cv::Mat out = pool_.acquire(renderer_->output_size(), CV_8UC3);
    renderer_->read_back(out);
    ctx.emit(kImage, std::move(out));
  }
}

void RenderScene::close(Context& ctx) {
  (void)ctx;
  renderer_.reset();
  context_.reset();
}

}  // namespace mxr::render
