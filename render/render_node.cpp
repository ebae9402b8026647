#include "render/render_node.hpp"

#include "render/gl_context.hpp"
#include "render/renderer.hpp"
#include "render/scene.hpp"

namespace mxr::render {

namespace {

std::string rgb_rule(const json& v) {
  if (v.size() != 3) return "must be [r, g, b] (got " + v.dump() + ")";
  for (const auto& c : v)
    if (c.get<double>() < 0 || c.get<double>() > 1)
      return "colour components are in 0..1 (got " + v.dump() + ")";
  return "";
}

glm::vec3 rgb(const Params& params, const std::string& name) {
  const auto v = params.numbers(name);
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
}

}  // namespace

NodeSpec RenderScene::spec() {
  return NodeSpec("render.scene",
                  "Draws video, virtual objects at marker poses and hand spheres, mono or stereo")
      .optional_input(kVideo, "image.bgr8", "camera frame: background of the (left) eye")
      .optional_input(kVideoRight, "image.bgr8", "right camera frame: background of the right eye")
      .optional_input(kMarkers, "markers", "marker poses that carry the scene's objects")
      .optional_input(kSpheres, "spheres3d", "hand bounding spheres, drawn see-through")
      .optional_input(kBlobs, "blobs2d", "boxes drawn in the left eye's pixels")
      .optional_input(kEvents, "events", "collisions: touched objects are highlighted")
      .latest_input(kRig, "rig", "stereo rig: each eye gets its own camera's K and pose")
      .output(kImage, "image.bgr8", "the rendered frame, read back (both eyes in one image)")
      .param("width", ParamKind::Int, 640, "eye image width").range(16, 8192).unit("px")
      .param("height", ParamKind::Int, 480, "eye image height").range(16, 8192).unit("px")
      .param("fx", ParamKind::Float, 525.0, "focal length x (used when no rig)").range(1, {}).unit("px")
      .param("fy", ParamKind::Float, 525.0, "focal length y (used when no rig)").range(1, {}).unit("px")
      .param("cx", ParamKind::Float, 319.5, "principal point x, OpenCV pixel centres").unit("px")
      .param("cy", ParamKind::Float, 239.5, "principal point y, OpenCV pixel centres").unit("px")
      .param("near", ParamKind::Float, 0.01, "near clipping depth").range(1e-6, {}).unit("m")
      .param("far", ParamKind::Float, 100.0, "far clipping depth").range(1e-6, {}).unit("m")
      .param("stereo", ParamKind::String, "mono", "eye layout")
      .choices(stereo_mode_names())
      .param("interaxial", ParamKind::Float, 0.065,
             "off-axis stereo (no rig): distance B between the virtual eyes")
      .range(0, {}).unit("m")
      .param("screen_depth", ParamKind::Float, 1.0,
             "off-axis stereo (no rig): depth S where parallax is 0")
      .range(1e-6, {}).unit("m")
      .param("objects", ParamKind::Json, json::array(), "the scene: list of objects (render/scene.hpp)")
      .check(check_scene)
      .param("window", ParamKind::Bool, false, "show a window (GLFW); else render headless (EGL)")
      .param("title", ParamKind::String, "mxr", "window title")
      .param("background", ParamKind::FloatArray, json::array({0, 0, 0}),
             "RGB 0..1 where no video is")
      .check(rgb_rule)
      .param("hand_colour", ParamKind::FloatArray, json::array({0.2, 0.6, 1.0}),
             "RGB 0..1 of the hand spheres")
      .check(rgb_rule)
      .param("hand_alpha", ParamKind::Float, 0.5, "opacity of the hand spheres").range(0, 1)
      .param("blob_colour", ParamKind::FloatArray, json::array({0, 1, 0}),
             "RGB 0..1 of the blob boxes")
      .check(rgb_rule)
      .param("read_back", ParamKind::Bool, true,
             "read each frame back and send it on `image` (off: window only)");
}

RenderScene::RenderScene() = default;
RenderScene::~RenderScene() = default;

void RenderScene::open(const Params& params, OpenContext& ctx) {
  RenderOptions options;
  options.eye_size = {static_cast<int>(params.integer("width")),
                      static_cast<int>(params.integer("height"))};
  options.mode = parse_stereo_mode(params.str("stereo"));
  options.near = params.number("near");
  options.far = params.number("far");
  if (options.far <= options.near)
    throw Error("far (" + std::to_string(options.far) + " m) must be beyond near (" +
                std::to_string(options.near) + " m)");
  options.background = rgb(params, "background");
  options.hand_colour = rgb(params, "hand_colour");
  options.hand_alpha = static_cast<float>(params.number("hand_alpha"));
  options.blob_colour = rgb(params, "blob_colour");
  const Intrinsics camera{params.number("fx"), params.number("fy"), params.number("cx"),
                          params.number("cy"), options.eye_size.width, options.eye_size.height};
  read_back_ = params.flag("read_back");
  const bool window = params.flag("window");
  if (!window && !read_back_)
    throw Error("window=false and read_back=false: the render would go nowhere; set one of them");
  if (!window && options.mode == StereoMode::QuadBuffer)
    throw Error("stereo 'quad_buffer' needs a window with a quad-buffered (stereo) OpenGL "
                "context, and headless rendering has none; use side_by_side, top_bottom or "
                "anaglyph");

  std::vector<SceneObject> scene = parse_scene(params.raw("objects"));
  highlighted_.assign(scene.size(), false);
  context_ = window ? GlContext::window(output_size(options.mode, options.eye_size),
                                        params.str("title") + " (" + ctx.node_id() + ")",
                                        options.mode == StereoMode::QuadBuffer)
                    : GlContext::headless();
  renderer_ = std::make_unique<Renderer>(options, std::move(scene));
  gl_thread_ = std::this_thread::get_id();
  // Without a rig: the params' camera, or off-axis eyes around it (2.6.2).
  const EyeCamera centre{camera, glm::dmat4(1.0)};
  eyes_ = eye_count(options.mode) == 2
              ? off_axis_eyes(camera, params.number("interaxial"), params.number("screen_depth"))
              : std::array<EyeCamera, 2>{centre, centre};
}

const std::array<EyeCamera, 2>& RenderScene::eyes_for(const Packet* rig_packet) {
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
    eyes_ = rig_eyes(rig.K1, rig.K2, rig.R, rig.T, eye);
  } else {
    const EyeCamera left{intrinsics_from(rig.K1, eye), glm::dmat4(1.0)};
    eyes_ = {left, left};
  }
  return eyes_;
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
  frame.markers = ctx.get(kMarkers);
  frame.spheres = ctx.get(kSpheres);
  frame.blobs = ctx.get(kBlobs);
  if (const Events* events = ctx.get(kEvents)) {
    const auto& scene = renderer_->scene();
    for (std::size_t i = 0; i < scene.size(); ++i) {
      bool touched = false;
      for (const Event& e : *events)
        if (e.object == scene[i].name && e.kind != "exit") touched = true;
      highlighted_[i] = touched;
    }
    frame.highlighted = &highlighted_;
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
