#include "bench/io/hand_ar_loop.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "nodes/band_pool.hpp"
#include "nodes/body/bounding.hpp"
#include "nodes/body/sphere.hpp"
#include "nodes/extract/colour.hpp"
#include "nodes/extract/foreground.hpp"
#include "nodes/extract/shadow.hpp"
#include "nodes/interact/collision.hpp"
#include "nodes/io/nodes.hpp"
#include "nodes/marker/apriltag_node.hpp"
#include "nodes/morph/morph.hpp"
#include "nodes/stereo/nodes.hpp"
#include "render/gl_context.hpp"
#include "render/render_node.hpp"
#include "render/renderer.hpp"

namespace mxr::bench {

namespace {

namespace fs = std::filesystem;

// The validated params of node `id`, which must be of `type`.
const Params& params_of(const Graph& graph, const std::string& id, const std::string& type) {
  const int i = graph.find_node(id);
  if (i < 0) throw Error(graph.file + ": the hand_ar loop needs a node '" + id + "' (" + type + ")");
  const NodeInstance& n = graph.nodes[static_cast<std::size_t>(i)];
  if (n.type->spec.type != type)
    throw Error(graph.file + ": node '" + id + "' is " + n.type->spec.type + ", the hand_ar loop calls " + type +
                "'s functions");
  return n.params;
}

// A JSON-lines log as sink.jsonl writes it.
class Log {
 public:
  Log(const std::string& path, std::string type) : path_(path), type_(std::move(type)) {
    if (!fs::path(path).parent_path().empty()) fs::create_directories(fs::path(path).parent_path());
    file_.open(path);
    if (!file_) throw Error("cannot write '" + path + "'");
  }
  void write(std::int64_t seq, const json& value) {
    file_ << json{{"seq", seq}, {"type", type_}, {"value", value}}.dump() << '\n';
    if (!file_) throw Error("cannot write '" + path_ + "'");
  }
  void flush() { file_.flush(); }

 private:
  std::string path_, type_;
  std::ofstream file_;
};

}  // namespace

struct HandArLoop::State {
  // source.synthetic_ar
  std::int64_t count = 0;
  std::unique_ptr<SyntheticArRenderer> source;
  SyntheticArFrame frame;
  // stereo.block_match
  std::unique_ptr<stereo::BlockMatcher> matcher;
  cv::Mat left_grey, right_grey, disparity;
  // marker.apriltag
  std::unique_ptr<marker::AprilTagDetector> detector;
  marker::PoseRequest pose;
  std::unique_ptr<BandPool> refine_pool;
  std::map<int, marker::MarkerTemplate> templates;
  marker::RefineTracks refine_tracks;  // as the node keeps them
  cv::Mat tag_grey;
  // hand/foreground: ForegroundExtractor1 on BGR, its background the mean of the first
  // learn_frames frames
  int learn_frames = 0, learned = 0, threshold = 0;
  ChannelCombine combine = ChannelCombine::All;
  cv::Mat accumulator, background, foreground;
  // hand/shadow, hand/colour, hand/skin, hand/clean, hand/ellipse, hand/sphere
  ShadowParams shadow;
  cv::Mat background_hsv, object, shadow_mask;
  HsvRange skin;
  cv::Mat colour, both, clean;
  cv::Mat kernel;
  int iterations = 1;
  BlobOptions blob_options;
  BlobScratch blob_scratch;
  SphereOptions sphere_options;
  std::vector<float> sphere_scratch;
  // touch
  SceneState scene;
  double margin = 0, frame_rate = 30;
  // render and video (with render only); the context first, so it outlives the renderer
  bool render = false;
  std::unique_ptr<render::GlContext> context;
  std::unique_ptr<render::Renderer> renderer;
  cv::Mat rendered;
  VideoFileOptions video;
  cv::VideoWriter writer;
  // events, spheres
  std::unique_ptr<Log> events_log, spheres_log;
};

HandArLoop::HandArLoop(const Graph& graph, bool render) : s_(std::make_unique<State>()) {
  State& s = *s_;
  const Params& cam = params_of(graph, "cam", "source.synthetic_ar");
  s.source = std::make_unique<SyntheticArRenderer>(synthetic_ar_options(cam));
  s.count = cam.raw("count").get<std::int64_t>();
  if (s.count < 0) throw Error(graph.file + ": node 'cam': the hand_ar loop needs a frame count (count >= 0)");

  s.matcher = std::make_unique<stereo::BlockMatcher>(
      stereo::BlockMatchNode::options(params_of(graph, "disparity", "stereo.block_match")));

  const Params& tag = params_of(graph, "tag", "marker.apriltag");
  const marker::AprilTagConfig tag_config = marker::AprilTagNode::config(tag);
  s.pose = marker::AprilTagNode::Pose::read(tag);
  if (!s.pose.sizes) throw Error(graph.file + ": node 'tag': the hand_ar loop needs a tag_size (the pose carries the scene)");
  s.detector = std::make_unique<marker::AprilTagDetector>(tag_config);
  s.refine_pool = std::make_unique<BandPool>(tag_config.threads);

  using F = ForegroundExtractor;
  const Params& fg = params_of(graph, "hand/foreground", "extract.foreground");
  if (fg.get(F::kMethod) != F::Method::PerChannel || fg.get(F::kSpace) != F::Space::Bgr ||
      fg.get(F::kLearn) != F::Learn::Mean || fg.get(F::kLearnRate) != 0 || !fg.get(F::kBackgroundFile).empty() ||
      fg.get(F::kLearnFrames) <= 0)
    throw Error(graph.file + ": node 'hand/foreground': the hand_ar loop does what hand.json asks (method "
                "per_channel, space bgr, a mean background learned over learn_frames > 0, learn_rate 0, no file)");
  s.learn_frames = fg.get(F::kLearnFrames);
  s.threshold = static_cast<int>(fg.get(F::kThreshold));
  s.combine = fg.get(F::kCombine);

  s.shadow = ShadowSuppressor::options(params_of(graph, "hand/shadow", "extract.shadow"));
  s.skin = ColourExtractor::range(params_of(graph, "hand/colour", "extract.colour"));
  params_of(graph, "hand/skin", "mask.and");  // cv::bitwise_and, no params
  const Params& open = params_of(graph, "hand/clean", "morph.open");
  s.kernel = structuring_element(open.get(Opening::kShape), open.get(Opening::kSize));
  s.iterations = open.get(Opening::kIterations);
  s.blob_options = BoundingEllipse::options(params_of(graph, "hand/ellipse", "body.bounding_ellipse"));
  s.sphere_options = BoundingSphere::options(params_of(graph, "hand/sphere", "body.bounding_sphere"));

  const Params& touch = params_of(graph, "touch", "interact.collision");
  s.scene = initial_state(std::make_shared<const Scene>(load_scene(touch.get(CollisionDetector::kScene), touch.base_dir())));
  s.margin = touch.get(CollisionDetector::kMargin);
  s.frame_rate = touch.get(CollisionDetector::kFrameRate);

  s.render = render;
  if (render) {
    using R = render::RenderScene;
    const Params& r = params_of(graph, "render", "render.scene");
    const render::RenderOptions options = R::options(r);
    if (r.get(R::kWindow) || render::eye_count(options.mode) != 1)
      throw Error(graph.file + ": node 'render': the hand_ar loop renders one eye headless, as hand_ar.json does");
    s.context = render::GlContext::headless();
    s.renderer = std::make_unique<render::Renderer>(
        options, std::make_shared<const Scene>(load_scene(r.get(R::kScene), r.base_dir())));
    s.video = video_file_options(params_of(graph, "video", "sink.video"));
    if (!fs::path(s.video.path).parent_path().empty()) fs::create_directories(fs::path(s.video.path).parent_path());
  }
  s.events_log = std::make_unique<Log>(params_of(graph, "events", "sink.jsonl").raw("path").get<std::string>(), "events");
  s.spheres_log = std::make_unique<Log>(params_of(graph, "spheres", "sink.jsonl").raw("path").get<std::string>(), "spheres3d");
}

HandArLoop::~HandArLoop() = default;

std::string compare_logs(const std::string& a, const std::string& b) {
  std::ifstream in_a(a), in_b(b);
  if (!in_a) return "cannot read '" + a + "'";
  if (!in_b) return "cannot read '" + b + "'";
  std::string line_a, line_b;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(in_a, line_a)), more_b = static_cast<bool>(std::getline(in_b, line_b));
    if (!more_a && !more_b) return "";
    if (more_a != more_b)
      return (more_a ? b : a) + " ends at line " + std::to_string(line) + ", " + (more_a ? a : b) + " goes on";
    const json ja = json::parse(line_a), jb = json::parse(line_b);
    if (ja.at("seq") != jb.at("seq") || ja.at("value") != jb.at("value"))
      return "line " + std::to_string(line) + ": " + a + " has " + ja.dump() + ", " + b + " has " + jb.dump();
  }
}

std::int64_t HandArLoop::run() {
  State& s = *s_;
  const Rig& rig = s.source->rig();
  const double dt = 1 / s.frame_rate;  // no frame is ever dropped here
  for (std::int64_t n = 0; n < s.count; ++n) {
    // cam
    s.source->render(n, s.frame);
    const cv::Mat& left = s.frame.left;
    const CameraModel camera = rectified_left_camera(rig);  // what tag, sphere and render ask the rig

    // disparity
    cv::cvtColor(left, s.left_grey, cv::COLOR_BGR2GRAY);
    cv::cvtColor(s.frame.right, s.right_grey, cv::COLOR_BGR2GRAY);
    s.matcher->compute(s.left_grey, s.right_grey, s.disparity);

    // tag: its own grey, as the node converts its input itself
    cv::cvtColor(left, s.tag_grey, cv::COLOR_BGR2GRAY);
    Markers markers;
    s.detector->detect(s.tag_grey, markers);
    marker::set_marker_poses(markers, *s.pose.sizes, camera);
    if (s.pose.refine)
      marker::refine_marker_poses(  // the node only logs the markers that kept their corner pose
          markers, s.tag_grey, *s.pose.sizes, camera, *s.pose.refine,
          [&s](int id) -> const marker::MarkerTemplate& {
            auto [it, added] = s.templates.try_emplace(id);
            if (added)
              it->second.image = marker::apriltag_image(s.detector->config().family, id, &it->second.black_lo,
                                                        &it->second.black_hi);
            return it->second;
          },
          *s.refine_pool, &s.refine_tracks);

    // hand/foreground, hand/shadow: no background (and no shadow) while it is learned
    const bool learning = s.learned < s.learn_frames;
    if (learning) {
      if (s.learned == 0) s.accumulator = cv::Mat::zeros(left.size(), CV_32FC3);
      cv::accumulate(left, s.accumulator);
      if (++s.learned == s.learn_frames) {
        s.accumulator *= 1.0 / s.learned;
        s.accumulator.convertTo(s.background, CV_8U);
        cv::cvtColor(s.background, s.background_hsv, cv::COLOR_BGR2HSV);
      }
      s.object = cv::Mat::zeros(left.size(), CV_8UC1);
    } else {
      foreground_bgr(left, s.background, s.threshold, s.combine, s.foreground);
      shadow_suppress_hsv(left, s.background_hsv, s.foreground, s.shadow, s.object, s.shadow_mask);
    }
    // hand/colour, hand/skin, hand/clean, hand/ellipse, hand/sphere
    colour_extract(left, s.skin, s.colour);
    cv::bitwise_and(s.colour, s.object, s.both);
    morph(s.both, MorphOp::Open, s.kernel, s.iterations, s.clean);
    Blobs2d blobs;
    blobs.reserve(static_cast<std::size_t>(s.blob_options.max_count));
    find_blobs(s.clean, s.blob_options, s.blob_scratch, blobs);
    Spheres3d spheres;
    bounding_spheres(blobs, s.disparity, camera, rig.baseline(), s.sphere_options, s.sphere_scratch, spheres);

    // touch
    Events events;
    collision_events(spheres, markers, s.margin, dt, s.scene, events);

    // render, video
    if (s.render) {
      render::FrameState view;
      view.eyes = {render::EyeCamera{camera}, render::EyeCamera{camera}};
      s.renderer->upload(0, left);
      view.video = {0, 0};
      view.spheres = &spheres;
      view.scene = &s.scene;
      s.renderer->draw(view);
      s.renderer->read_back(s.rendered);
      if (!s.writer.isOpened()) {
        const std::string& c = s.video.fourcc;
        if (!s.writer.open(s.video.path, cv::VideoWriter::fourcc(c[0], c[1], c[2], c[3]), s.video.fps,
                           s.rendered.size(), true))
          throw Error("cannot open video '" + s.video.path + "' for writing with fourcc " + c);
      }
      s.writer.write(s.rendered);
    }

    // events, spheres
    s.events_log->write(n, to_json(events));
    s.spheres_log->write(n, to_json(spheres));
  }
  s.writer.release();
  s.events_log->flush();
  s.spheres_log->flush();
  return s.count;
}

}  // namespace mxr::bench
