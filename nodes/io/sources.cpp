// Sources pace themselves: `fps` (0 = as fast as the graph takes them); `count` caps the
// stream (-1 = the whole input, or forever for generators and looping inputs); `loop`
// starts a finite input again. graphrun --frames N caps every source on top.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <optional>
#include <opencv2/videoio.hpp>

#include "nodes/io/image_files.hpp"
#include "nodes/io/nodes.hpp"
#include "nodes/io/synthetic_stereo.hpp"
#include "nodes/io/test_pattern.hpp"
#include "nodes/mat_pool.hpp"
#include "nodes/types.hpp"

namespace mxr {
namespace {

NodeSpec& pacing_params(NodeSpec& spec, std::int64_t default_count) {
  return spec.param("fps", ParamKind::Float, 0.0, "frames per second; 0 = as fast as the graph runs")
      .range(0, 1000)
      .unit("Hz")
      .param("count", ParamKind::Int, default_count, "packets to emit; -1 = all (or forever)")
      .range(-1, std::nullopt);
}

PixelFormat pixel_format(const std::string& name) {
  if (name == "gray8") return PixelFormat::Gray8;
  if (name == "disparity") return PixelFormat::Disparity;
  return PixelFormat::Bgr8;
}

const std::map<std::string, std::string> kFormatTypes = {
    {"bgr8", "image.bgr8"}, {"gray8", "image.gray8"}, {"disparity", "disparity"}};

// source.counter: emits 0, 1, 2, ... (offset by `start`) on `value` (int).
class Counter : public Node {
 public:
  static constexpr Out<std::int64_t> kValue{0, "value"};
  static NodeSpec spec() {
    NodeSpec s("source.counter", "Emits the integers start, start+1, ...");
    s.output(kValue, "int", "the count");
    pacing_params(s, 10).param("start", ParamKind::Int, 0, "first value");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    count_ = p.integer("count");
    start_ = p.integer("start");
    ctx.set_fps(p.number("fps"));
    ctx.set_length(count_);
  }
  void process(Context& ctx) override {
    if (count_ >= 0 && ctx.seq() >= count_) return ctx.end_of_stream();
    ctx.emit(kValue, start_ + ctx.seq());
  }

 private:
  std::int64_t count_ = 0, start_ = 0;
};

// source.test_pattern: synthetic BGR video (bars, checkerboard, moving ball, noise).
class TestPatternSource : public Node {
 public:
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static NodeSpec spec() {
    NodeSpec s("source.test_pattern", "Synthetic video: colour bars, checkerboard, a moving ball, noise");
    s.output(kImage, "image.bgr8", "the frame");
    pacing_params(s, 100)
        .param("pattern", ParamKind::Enum, "ball", "what to draw")
        .choices({"bars", "checkerboard", "ball", "noise"})
        .param("width", ParamKind::Int, 640, "frame width").range(8, 8192).unit("px")
        .param("height", ParamKind::Int, 480, "frame height").range(8, 8192).unit("px")
        .param("square", ParamKind::Int, 40, "checkerboard square").range(1, 4096).unit("px");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    pattern_ = parse_test_pattern(p.str("pattern"));
    size_ = {static_cast<int>(p.integer("width")), static_cast<int>(p.integer("height"))};
    square_ = static_cast<int>(p.integer("square"));
    count_ = p.integer("count");
    ctx.set_fps(p.number("fps"));
    ctx.set_length(count_);
    // Bars and checkerboard do not move: draw once, emit the same immutable frame.
    if (pattern_ == TestPattern::Bars || pattern_ == TestPattern::Checkerboard)
      draw_test_pattern(pattern_, size_, 0, square_, still_);
  }
  void process(Context& ctx) override {
    if (count_ >= 0 && ctx.seq() >= count_) return ctx.end_of_stream();
    if (!still_.empty()) return ctx.emit(kImage, still_);
    cv::Mat frame = pool_.acquire(size_, CV_8UC3);
    draw_test_pattern(pattern_, size_, ctx.seq(), square_, frame);
    ctx.emit(kImage, frame);
  }

 private:
  TestPattern pattern_ = TestPattern::Ball;
  cv::Size size_;
  int square_ = 40;
  std::int64_t count_ = 0;
  cv::Mat still_;
  MatPool pool_;
};

// The file list and position shared by the image-sequence sources.
class FileSequence {
 public:
  void open(const std::string& pattern, const Params& p) {
    files_ = list_files(pattern, static_cast<int>(p.integer("start")));
    loop_ = p.flag("loop");
    count_ = p.integer("count");
  }
  std::int64_t length() const {
    if (loop_) return count_;
    return count_ < 0 ? static_cast<std::int64_t>(files_.size())
                      : std::min<std::int64_t>(count_, static_cast<std::int64_t>(files_.size()));
  }
  // The file for packet `seq`, or "" when the stream is over.
  const std::string* at(std::int64_t seq) const {
    if (count_ >= 0 && seq >= count_) return nullptr;
    auto n = static_cast<std::int64_t>(files_.size());
    if (!loop_ && seq >= n) return nullptr;
    return &files_[static_cast<std::size_t>(seq % n)];
  }
  std::size_t size() const { return files_.size(); }

 private:
  std::vector<std::string> files_;
  bool loop_ = false;
  std::int64_t count_ = -1;
};

NodeSpec& sequence_params(NodeSpec& s) {
  return pacing_params(s, -1)
      .param("loop", ParamKind::Bool, false, "start again after the last file")
      .param("start", ParamKind::Int, 0, "first index of a printf pattern").range(0, std::nullopt)
      .param("format", ParamKind::Enum, "bgr8", "decode as BGR, gray, or disparity (float px)")
      .choices({"bgr8", "gray8", "disparity"})
      .param("scale", ParamKind::Float, 1.0, "disparity PNGs: stored value = disparity * scale")
      .range(1e-6, std::nullopt);
}

// source.images: an image sequence by glob ("dir/*.png") or printf pattern ("%06d.png").
class Images : public Node {
 public:
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static NodeSpec spec() {
    NodeSpec s("source.images", "Image files by glob or printf pattern, in sorted order");
    s.param("pattern", ParamKind::String, json(), "glob (*.png) or printf pattern (%06d.png) or one file");
    sequence_params(s);
    s.output_typed_by(kImage, "format", kFormatTypes, "the decoded image");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    files_.open(p.str("pattern"), p);
    format_ = pixel_format(p.str("format"));
    scale_ = p.number("scale");
    ctx.set_fps(p.number("fps"));
    ctx.set_length(files_.length());
  }
  void process(Context& ctx) override {
    const std::string* path = files_.at(ctx.seq());
    if (!path) return ctx.end_of_stream();
    ctx.emit(kImage, read_image(*path, format_, scale_));
  }

 private:
  FileSequence files_;
  PixelFormat format_ = PixelFormat::Bgr8;
  double scale_ = 1;
};

// source.stereo_images: left and right sequences paired by index; one seq per pair.
class StereoImages : public Node {
 public:
  static constexpr Out<cv::Mat> kLeft{0, "left"};
  static constexpr Out<cv::Mat> kRight{1, "right"};
  static NodeSpec spec() {
    NodeSpec s("source.stereo_images", "Left and right image files paired by index");
    s.param("left", ParamKind::String, json(), "left images: glob, printf pattern or one file")
        .param("right", ParamKind::String, json(), "right images: glob, printf pattern or one file");
    sequence_params(s);
    s.output_typed_by(kLeft, "format", kFormatTypes, "left image")
        .output_typed_by(kRight, "format", kFormatTypes, "right image");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    left_.open(p.str("left"), p);
    right_.open(p.str("right"), p);
    if (left_.size() != right_.size())
      throw Error("left matches " + std::to_string(left_.size()) + " files, right " +
                  std::to_string(right_.size()) + ": pairs need equal counts");
    format_ = pixel_format(p.str("format"));
    scale_ = p.number("scale");
    ctx.set_fps(p.number("fps"));
    ctx.set_length(left_.length());
  }
  void process(Context& ctx) override {
    const std::string* l = left_.at(ctx.seq());
    const std::string* r = right_.at(ctx.seq());
    if (!l || !r) return ctx.end_of_stream();
    cv::Mat left = read_image(*l, format_, scale_), right = read_image(*r, format_, scale_);
    if (left.size() != right.size())
      throw Error("'" + *l + "' is " + std::to_string(left.cols) + "x" + std::to_string(left.rows) + " but '" + *r +
                  "' is " + std::to_string(right.cols) + "x" + std::to_string(right.rows));
    ctx.emit(kLeft, std::move(left));
    ctx.emit(kRight, std::move(right));
  }

 private:
  FileSequence left_, right_;
  PixelFormat format_ = PixelFormat::Bgr8;
  double scale_ = 1;
};

// source.video: frames of a video file (OpenCV videoio / FFmpeg).
class Video : public Node {
 public:
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static NodeSpec spec() {
    NodeSpec s("source.video", "Frames of a video file");
    s.output(kImage, "image.bgr8", "the frame");
    s.param("path", ParamKind::String, json(), "video file");
    pacing_params(s, -1).param("loop", ParamKind::Bool, false, "start again at the end");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    path_ = p.str("path");
    if (!std::filesystem::exists(path_)) throw Error("video file '" + path_ + "' does not exist");
    if (!cap_.open(path_) || !cap_.isOpened()) throw Error("cannot open video '" + path_ + "'");
    loop_ = p.flag("loop");
    count_ = p.integer("count");
    auto frames = static_cast<std::int64_t>(cap_.get(cv::CAP_PROP_FRAME_COUNT));
    ctx.set_fps(p.number("fps"));
    if (!loop_ && frames > 0) ctx.set_length(count_ < 0 ? frames : std::min(count_, frames));
    else if (count_ >= 0) ctx.set_length(count_);
  }
  void process(Context& ctx) override {
    if (count_ >= 0 && ctx.seq() >= count_) return ctx.end_of_stream();
    // read() decodes into a buffer of the right size in place; packets still held
    // downstream keep theirs.
    cv::Mat frame = pool_.acquire(size_, CV_8UC3);
    if (!cap_.read(frame) && loop_ && ctx.seq() > 0) {
      cap_.set(cv::CAP_PROP_POS_FRAMES, 0);
      cap_.read(frame);
    }
    if (frame.empty()) {
      if (ctx.seq() == 0) throw Error("video '" + path_ + "' has no frames OpenCV can decode");
      return ctx.end_of_stream();
    }
    size_ = frame.size();
    ctx.emit(kImage, std::move(frame));
  }

 private:
  std::string path_;
  cv::VideoCapture cap_;
  bool loop_ = false;
  std::int64_t count_ = -1;
  cv::Size size_{1, 1};  // the last frame's
  MatPool pool_;
};

// source.camera: a live camera through OpenCV videoio (V4L2 on Linux).
class Camera : public Node {
 public:
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static NodeSpec spec() {
    NodeSpec s("source.camera", "Frames of a live camera (V4L2 through OpenCV)");
    s.output(kImage, "image.bgr8", "the frame");
    s.param("device", ParamKind::String, "/dev/video0", "device path, or an index such as \"0\"")
        .param("width", ParamKind::Int, 640, "requested width; 0 = the camera's").range(0, 8192).unit("px")
        .param("height", ParamKind::Int, 480, "requested height; 0 = the camera's").range(0, 8192).unit("px")
        .param("camera_fps", ParamKind::Float, 30.0, "requested capture rate; 0 = the camera's").range(0, 1000).unit("Hz")
        .param("count", ParamKind::Int, -1, "frames to take; -1 = until stopped").range(-1, std::nullopt);
    return s;
  }
  void open(const Params& p, OpenContext&) override {
    device_ = p.str("device");
    bool index = !device_.empty() && std::all_of(device_.begin(), device_.end(), ::isdigit);
    bool opened = index ? cap_.open(std::stoi(device_), cv::CAP_V4L2) : cap_.open(device_, cv::CAP_V4L2);
    if (!opened || !cap_.isOpened()) throw Error("cannot open camera '" + device_ + "'");
    if (p.integer("width") > 0) cap_.set(cv::CAP_PROP_FRAME_WIDTH, static_cast<double>(p.integer("width")));
    if (p.integer("height") > 0) cap_.set(cv::CAP_PROP_FRAME_HEIGHT, static_cast<double>(p.integer("height")));
    if (p.number("camera_fps") > 0) cap_.set(cv::CAP_PROP_FPS, p.number("camera_fps"));
    count_ = p.integer("count");
  }
  void process(Context& ctx) override {
    if (count_ >= 0 && ctx.seq() >= count_) return ctx.end_of_stream();
    cv::Mat frame = pool_.acquire(size_, CV_8UC3);
    // The camera paces the graph: read() waits for the next frame.
    if (!cap_.read(frame) || frame.empty()) throw Error("camera '" + device_ + "' gave no frame");
    size_ = frame.size();
    ctx.emit(kImage, std::move(frame));
  }

 private:
  std::string device_;
  cv::VideoCapture cap_;
  std::int64_t count_ = -1;
  cv::Size size_{1, 1};  // the last frame's
  MatPool pool_;
};

// source.synthetic_stereo: a rectified stereo pair of a textured wall and a coloured ball
// moving in depth, with the rig and the exact truth: mxr's own default input.
class SyntheticStereo : public Node {
 public:
  static constexpr Out<cv::Mat> kLeft{0, "left"};
  static constexpr Out<cv::Mat> kRight{1, "right"};
  static constexpr Out<Rig> kRig{2, "rig"};
  static constexpr Out<Spheres3d> kTruth{3, "truth"};
  static constexpr Out<cv::Mat> kDisparity{4, "disparity"};
  static NodeSpec spec() {
    NodeSpec s("source.synthetic_stereo", "Synthetic stereo rig: a ball moving in front of a textured wall, with truth");
    s.output(kLeft, "image.bgr8", "left image")
        .output(kRight, "image.bgr8", "right image")
        .output(kRig, "rig", "the rig (rectified, no distortion)")
        .output(kTruth, "spheres3d", "the ball's true centre and radius")
        .output(kDisparity, "disparity", "true left disparity");
    pacing_params(s, 120)
        .param("width", ParamKind::Int, 640, "image width").range(64, 4096).unit("px")
        .param("height", ParamKind::Int, 480, "image height").range(48, 4096).unit("px")
        .param("focal", ParamKind::Float, 500.0, "focal length").range(10, 10000).unit("px")
        .param("baseline", ParamKind::Float, 0.06, "distance between the cameras").range(0.001, 10).unit("m")
        .param("wall_depth", ParamKind::Float, 2.0, "depth of the textured wall").range(0.1, 100).unit("m")
        .param("ball_radius", ParamKind::Float, 0.07, "the ball's radius").range(0.001, 10).unit("m")
        .param("near", ParamKind::Float, 0.7, "the ball's nearest depth").range(0.05, 100).unit("m")
        .param("far", ParamKind::Float, 1.4, "the ball's farthest depth").range(0.05, 100).unit("m")
        .param("hue", ParamKind::Int, 60, "the ball's hue (OpenCV scale)").range(0, 179)
        .param("frames_per_cycle", ParamKind::Int, 120, "frames for one loop of the ball's path").range(1, 100000)
        .param("seed", ParamKind::Int, 7, "texture seed").range(0, 1 << 30);
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    SyntheticScene scene;
    scene.size = {static_cast<int>(p.integer("width")), static_cast<int>(p.integer("height"))};
    scene.focal = p.number("focal");
    scene.baseline = p.number("baseline");
    scene.wall_depth = p.number("wall_depth");
    scene.ball_radius = p.number("ball_radius");
    scene.near = p.number("near");
    scene.far = p.number("far");
    scene.hue = static_cast<int>(p.integer("hue"));
    scene.frames_per_cycle = static_cast<int>(p.integer("frames_per_cycle"));
    scene.seed = static_cast<unsigned>(p.integer("seed"));
    if (scene.near > scene.far) throw Error("near (" + std::to_string(scene.near) + " m) is beyond far (" + std::to_string(scene.far) + " m)");
    if (scene.far + scene.ball_radius >= scene.wall_depth)
      throw Error("the ball (far " + std::to_string(scene.far) + " m + radius) must stay in front of the wall at " +
                  std::to_string(scene.wall_depth) + " m");
    renderer_.emplace(scene);
    rig_ = synthetic_rig(scene);
    count_ = p.integer("count");
    ctx.set_fps(p.number("fps"));
    ctx.set_length(count_);
  }
  void process(Context& ctx) override {
    if (count_ >= 0 && ctx.seq() >= count_) return ctx.end_of_stream();
    const cv::Size size = renderer_->scene().size;
    cv::Mat left = left_.acquire(size, CV_8UC3), right = right_.acquire(size, CV_8UC3);
    cv::Mat disparity = disparity_.acquire(size, CV_32F);
    renderer_->render(ctx.seq(), left, right, &disparity);
    ctx.emit(kLeft, left);
    ctx.emit(kRight, right);
    ctx.emit(kRig, rig_);
    ctx.emit(kTruth, Spheres3d{synthetic_ball(renderer_->scene(), ctx.seq())});
    ctx.emit(kDisparity, disparity);
  }

 private:
  std::optional<SyntheticStereoRenderer> renderer_;
  Rig rig_;
  std::int64_t count_ = 0;
  MatPool left_, right_, disparity_;
};

}  // namespace

void register_io_sources(Registry& registry) {
  registry.add<Counter>();
  registry.add<TestPatternSource>();
  registry.add<Images>();
  registry.add<StereoImages>();
  registry.add<Video>();
  registry.add<SyntheticStereo>();
  registry.add<Camera>();
}

}  // namespace mxr
