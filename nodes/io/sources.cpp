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
#include "nodes/io/synthetic_ar.hpp"
#include "nodes/io/synthetic_stereo.hpp"
#include "nodes/io/test_pattern.hpp"
#include "nodes/mat_pool.hpp"
#include "nodes/types.hpp"
#include "runtime/log.hpp"

namespace mxr {
namespace {

// fps and count, shared by the sources of node class N.
template <class N>
struct Pacing {
  static inline const ParamHandle<N, double> kFps{"fps"};
  static inline const ParamHandle<N, std::int64_t> kCount{"count"};
  static NodeSpec& declare(NodeSpec& spec, std::int64_t default_count) {
    return spec.param(kFps, 0.0, "frames per second; 0 = as fast as the graph runs")
        .range(0, 1000)
        .unit("Hz")
        .param(kCount, default_count, "packets to emit; -1 = all (or forever)")
        .range(-1, std::nullopt);
  }
};

const std::map<std::string, std::string> kFormatTypes = {
    {"bgr8", "image.bgr8"}, {"gray8", "image.gray8"}, {"disparity", "disparity"}};

// source.counter: emits 0, 1, 2, ... (offset by `start`) on `value` (int).
class Counter : public NodeBase<Counter> {
 public:
  using Pace = Pacing<Counter>;
  static constexpr Out<std::int64_t> kValue{0, "value"};
  static inline const Param<std::int64_t> kStart{"start"};
  static NodeSpec spec() {
    NodeSpec s("source.counter", "Emits the integers start, start+1, ...");
    s.output(kValue, "int", "the count");
    Pace::declare(s, 10).param(kStart, 0, "first value");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    start_ = p.get(kStart);
    ctx.set_fps(p.get(Pace::kFps));
    ctx.end_after(p.get(Pace::kCount));
  }
  void process(Context& ctx) override { ctx.emit(kValue, start_ + ctx.seq()); }

 private:
  std::int64_t start_ = 0;
};

// source.test_pattern: synthetic BGR video (bars, checkerboard, moving ball, noise).
class TestPatternSource : public NodeBase<TestPatternSource> {
 public:
  using Pace = Pacing<TestPatternSource>;
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static inline const Param<TestPattern> kPattern{"pattern",
                                                  {{"bars", TestPattern::Bars},
                                                   {"checkerboard", TestPattern::Checkerboard},
                                                   {"ball", TestPattern::Ball},
                                                   {"noise", TestPattern::Noise}}};
  static inline const Param<int> kWidth{"width"}, kHeight{"height"}, kSquare{"square"};
  static NodeSpec spec() {
    NodeSpec s("source.test_pattern", "Synthetic video: colour bars, checkerboard, a moving ball, noise");
    s.output(kImage, "image.bgr8", "the frame");
    Pace::declare(s, 100)
        .param(kPattern, TestPattern::Ball, "what to draw")
        .param(kWidth, 640, "frame width").range(8, 8192).unit("px")
        .param(kHeight, 480, "frame height").range(8, 8192).unit("px")
        .param(kSquare, 40, "checkerboard square").range(1, 4096).unit("px");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    pattern_ = p.get(kPattern);
    size_ = {p.get(kWidth), p.get(kHeight)};
    square_ = p.get(kSquare);
    ctx.set_fps(p.get(Pace::kFps));
    ctx.end_after(p.get(Pace::kCount));
    // Bars and checkerboard do not move: draw once, emit the same immutable frame.
    if (pattern_ == TestPattern::Bars || pattern_ == TestPattern::Checkerboard)
      draw_test_pattern(pattern_, size_, 0, square_, still_);
  }
  void process(Context& ctx) override {
    if (!still_.empty()) return ctx.emit(kImage, still_);
    cv::Mat frame = pool_.acquire(size_, CV_8UC3);
    draw_test_pattern(pattern_, size_, ctx.seq(), square_, frame);
    ctx.emit(kImage, frame);
  }

 private:
  TestPattern pattern_ = TestPattern::Ball;
  cv::Size size_;
  int square_ = 40;
  cv::Mat still_;
  MatPool pool_;
};

// The params of the image-sequence sources of node class N: pacing, loop, start, format.
template <class N>
struct SequenceParams {
  using Pace = Pacing<N>;
  static inline const ParamHandle<N, bool> kLoop{"loop"};
  static inline const ParamHandle<N, int> kStart{"start"};
  static inline const ParamHandle<N, PixelFormat> kFormat{
      "format", {{"bgr8", PixelFormat::Bgr8}, {"gray8", PixelFormat::Gray8}, {"disparity", PixelFormat::Disparity}}};
  static inline const ParamHandle<N, double> kScale{"scale"};
  static NodeSpec& declare(NodeSpec& s) {
    return Pace::declare(s, -1)
        .param(kLoop, false, "start again after the last file")
        .param(kStart, 0, "first index of a printf pattern").range(0, std::nullopt)
        .param(kFormat, PixelFormat::Bgr8, "decode as BGR, gray, or disparity (float px)")
        .param(kScale, 1.0, "disparity PNGs: stored value = disparity * scale")
        .range(1e-6, std::nullopt);
  }
};

// The file list and position shared by the image-sequence sources. A sequence that
// repeats (loop, with a count beyond its files or none) keeps its decoded frames while they
// fit in kCacheBytes, so a looped photo is decoded once instead of every frame (4.3 ms for
// the VGA JPEG of graphs/ar_demo.json); the frames are immutable packets, shared as they are.
class FileSequence {
 public:
  static constexpr std::size_t kCacheBytes = std::size_t{256} << 20;

  template <class N>
  void open(const std::string& pattern, const Params& p, SequenceParams<N>) {
    using S = SequenceParams<N>;
    files_ = list_files(pattern, p.get(S::kStart));
    loop_ = p.get(S::kLoop);
    count_ = p.get(S::Pace::kCount);
    format_ = p.get(S::kFormat);
    scale_ = p.get(S::kScale);
    const bool repeats = loop_ && (count_ < 0 || count_ > static_cast<std::int64_t>(files_.size()));
    decoded_.assign(repeats ? files_.size() : 0, cv::Mat());
  }
  std::int64_t length() const {
    if (loop_) return count_;
    return count_ < 0 ? static_cast<std::int64_t>(files_.size())
                      : std::min<std::int64_t>(count_, static_cast<std::int64_t>(files_.size()));
  }
  // The file for packet `seq` < length(); a loop starts again after the last file.
  const std::string& at(std::int64_t seq) const { return files_[index(seq)]; }
  // Its image, decoded as the params ask (read_image), or as decoded last time round.
  cv::Mat image(std::int64_t seq) {
    const std::size_t i = index(seq);
    if (i < decoded_.size() && !decoded_[i].empty()) return decoded_[i];
    cv::Mat m = read_image(files_[i], format_, scale_);
    const std::size_t bytes = m.total() * m.elemSize();
    if (i < decoded_.size() && cached_bytes_ + bytes <= kCacheBytes) {
      decoded_[i] = m;
      cached_bytes_ += bytes;
    }
    return m;
  }
  std::size_t size() const { return files_.size(); }

 private:
  std::size_t index(std::int64_t seq) const {
    return static_cast<std::size_t>(seq % static_cast<std::int64_t>(files_.size()));
  }

  std::vector<std::string> files_;
  bool loop_ = false;
  std::int64_t count_ = -1;
  PixelFormat format_ = PixelFormat::Bgr8;
  double scale_ = 1;
  std::vector<cv::Mat> decoded_;  // by file, for a sequence that repeats
  std::size_t cached_bytes_ = 0;
};

std::string check_file_pattern(const json& v) { return frame_pattern_problem(v.get<std::string>(), true); }

// source.images: an image sequence by glob ("dir/*.png") or printf pattern ("%06d.png").
class Images : public NodeBase<Images> {
 public:
  using Seq = SequenceParams<Images>;
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static inline const Param<InputPath> kPattern{"pattern"};
  static NodeSpec spec() {
    NodeSpec s("source.images", "Image files by glob or printf pattern, in sorted order");
    s.required(kPattern, "glob (*.png) or printf pattern (%06d.png) or one file").check(check_file_pattern);
    Seq::declare(s);
    s.output_typed_by(kImage, Seq::kFormat, kFormatTypes, "the decoded image");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    files_.open(p.get(kPattern), p, Seq{});
    ctx.set_fps(p.get(Seq::Pace::kFps));
    ctx.end_after(files_.length());
  }
  void process(Context& ctx) override { ctx.emit(kImage, files_.image(ctx.seq())); }

 private:
  FileSequence files_;
};

// source.stereo_images: left and right sequences paired by index; one seq per pair.
class StereoImages : public NodeBase<StereoImages> {
 public:
  using Seq = SequenceParams<StereoImages>;
  static constexpr Out<cv::Mat> kLeft{0, "left"};
  static constexpr Out<cv::Mat> kRight{1, "right"};
  static inline const Param<InputPath> kLeftFiles{"left"}, kRightFiles{"right"};
  static NodeSpec spec() {
    NodeSpec s("source.stereo_images", "Left and right image files paired by index");
    s.required(kLeftFiles, "left images: glob, printf pattern or one file")
        .check(check_file_pattern)
        .required(kRightFiles, "right images: glob, printf pattern or one file")
        .check(check_file_pattern);
    Seq::declare(s);
    s.output_typed_by(kLeft, Seq::kFormat, kFormatTypes, "left image")
        .output_typed_by(kRight, Seq::kFormat, kFormatTypes, "right image");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    left_.open(p.get(kLeftFiles), p, Seq{});
    right_.open(p.get(kRightFiles), p, Seq{});
    if (left_.size() != right_.size())
      throw Error("left matches " + std::to_string(left_.size()) + " files, right " +
                  std::to_string(right_.size()) + ": pairs need equal counts");
    ctx.set_fps(p.get(Seq::Pace::kFps));
    ctx.end_after(left_.length());
  }
  void process(Context& ctx) override {
    const std::string& l = left_.at(ctx.seq());
    const std::string& r = right_.at(ctx.seq());
    cv::Mat left = left_.image(ctx.seq()), right = right_.image(ctx.seq());
    if (left.size() != right.size())
      throw Error("'" + l + "' is " + std::to_string(left.cols) + "x" + std::to_string(left.rows) + " but '" + r +
                  "' is " + std::to_string(right.cols) + "x" + std::to_string(right.rows));
    ctx.emit(kLeft, std::move(left));
    ctx.emit(kRight, std::move(right));
  }

 private:
  FileSequence left_, right_;
};

// source.video: frames of a video file (OpenCV videoio / FFmpeg).
class Video : public NodeBase<Video> {
 public:
  using Pace = Pacing<Video>;
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static inline const Param<InputPath> kPath{"path"};
  static inline const Param<bool> kLoop{"loop"};
  static NodeSpec spec() {
    NodeSpec s("source.video", "Frames of a video file");
    s.output(kImage, "image.bgr8", "the frame");
    s.required(kPath, "video file");
    Pace::declare(s, -1).param(kLoop, false, "start again at the end");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    path_ = p.get(kPath);
    if (!std::filesystem::exists(path_)) throw Error("video file '" + path_ + "' does not exist");
    if (!cap_.open(path_) || !cap_.isOpened()) throw Error("cannot open video '" + path_ + "'");
    loop_ = p.get(kLoop);
    const std::int64_t count = p.get(Pace::kCount);
    auto frames = static_cast<std::int64_t>(cap_.get(cv::CAP_PROP_FRAME_COUNT));
    ctx.set_fps(p.get(Pace::kFps));
    // The container's frame count is an estimate: the progress bar's, not the end.
    if (!loop_ && frames > 0) ctx.set_length(count < 0 ? frames : std::min(count, frames));
    ctx.end_after(count);
  }
  void process(Context& ctx) override {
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
  cv::Size size_{1, 1};  // the last frame's
  MatPool pool_;
};

// source.camera: a live camera through OpenCV videoio (V4L2 on Linux).
class Camera : public NodeBase<Camera> {
 public:
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static inline const Param<std::string> kDevice{"device"};
  static inline const Param<int> kWidth{"width"}, kHeight{"height"};
  static inline const Param<double> kCameraFps{"camera_fps"};
  static inline const Param<std::int64_t> kCount{"count"};
  static NodeSpec spec() {
    NodeSpec s("source.camera", "Frames of a live camera (V4L2 through OpenCV)");
    s.output(kImage, "image.bgr8", "the frame");
    s.param(kDevice, "/dev/video0", "device path, or an index such as \"0\"")
        .param(kWidth, 640, "requested width; 0 = the camera's").range(0, 8192).unit("px")
        .param(kHeight, 480, "requested height; 0 = the camera's").range(0, 8192).unit("px")
        .param(kCameraFps, 30.0, "requested capture rate; 0 = the camera's").range(0, 1000).unit("Hz")
        .param(kCount, -1, "frames to take; -1 = until stopped").range(-1, std::nullopt);
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    device_ = p.get(kDevice);
    bool index = !device_.empty() && std::all_of(device_.begin(), device_.end(), ::isdigit);
    bool opened = index ? cap_.open(std::stoi(device_), cv::CAP_V4L2) : cap_.open(device_, cv::CAP_V4L2);
    if (!opened || !cap_.isOpened()) throw Error("cannot open camera '" + device_ + "'");
    if (p.get(kWidth) > 0) cap_.set(cv::CAP_PROP_FRAME_WIDTH, p.get(kWidth));
    if (p.get(kHeight) > 0) cap_.set(cv::CAP_PROP_FRAME_HEIGHT, p.get(kHeight));
    if (p.get(kCameraFps) > 0) cap_.set(cv::CAP_PROP_FPS, p.get(kCameraFps));
    ctx.end_after(p.get(kCount));
  }
  void process(Context& ctx) override {
    cv::Mat frame = pool_.acquire(size_, CV_8UC3);
    // The camera paces the graph: read() waits for the next frame. A camera that never
    // delivered is an error; one that stops (unplugged) ends the stream, saying so.
    if (!cap_.read(frame) || frame.empty()) {
      if (ctx.seq() == 0) throw Error("camera '" + device_ + "' gave no frame");
      ctx.log().warn("camera '{}' stopped delivering after {} frames; ending the stream", device_, ctx.seq());
      return ctx.end_of_stream();
    }
    size_ = frame.size();
    ctx.emit(kImage, std::move(frame));
  }

 private:
  std::string device_;
  cv::VideoCapture cap_;
  cv::Size size_{1, 1};  // the last frame's
  MatPool pool_;
};

// source.synthetic_stereo: a rectified stereo pair of a textured wall and a coloured ball
// moving in depth, with the rig and the exact truth: mxr's own default input.
class SyntheticStereo : public NodeBase<SyntheticStereo> {
 public:
  using Pace = Pacing<SyntheticStereo>;
  static inline const Param<int> kWidth{"width"}, kHeight{"height"}, kHue{"hue"}, kFramesPerCycle{"frames_per_cycle"},
      kSeed{"seed"};
  static inline const Param<double> kFocal{"focal"}, kBaseline{"baseline"}, kWallDepth{"wall_depth"},
      kBallRadius{"ball_radius"}, kNear{"near"}, kFar{"far"};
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
    Pace::declare(s, 120)
        .param(kWidth, 640, "image width").range(64, 4096).unit("px")
        .param(kHeight, 480, "image height").range(48, 4096).unit("px")
        .param(kFocal, 500.0, "focal length").range(10, 10000).unit("px")
        .param(kBaseline, 0.06, "distance between the cameras").range(0.001, 10).unit("m")
        .param(kWallDepth, 2.0, "depth of the textured wall").range(0.1, 100).unit("m")
        .param(kBallRadius, 0.07, "the ball's radius").range(0.001, 10).unit("m")
        .param(kNear, 0.7, "the ball's nearest depth").range(0.05, 100).unit("m")
        .param(kFar, 1.4, "the ball's farthest depth").range(0.05, 100).unit("m")
        .param(kHue, 60, "the ball's hue (OpenCV scale)").range(0, 179)
        .param(kFramesPerCycle, 120, "frames for one loop of the ball's path").range(1, 100000)
        .param(kSeed, 7, "texture seed").range(0, 1 << 30)
        .rule(kFar, "near <= far", [](const Params& p) { return ordered(p, kNear, kFar); })
        .rule(kWallDepth, "the ball stays in front of the wall", [](const Params& p) {
          return p.get(kFar) + p.get(kBallRadius) < p.get(kWallDepth)
                     ? std::string()
                     : "must be beyond far + ball_radius (" + json(p.get(kFar) + p.get(kBallRadius)).dump() +
                           " m), so the ball stays in front of the wall (got " + json(p.get(kWallDepth)).dump() + ")";
        });
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    SyntheticScene scene;
    scene.size = {p.get(kWidth), p.get(kHeight)};
    scene.focal = p.get(kFocal);
    scene.baseline = p.get(kBaseline);
    scene.wall_depth = p.get(kWallDepth);
    scene.ball_radius = p.get(kBallRadius);
    scene.near = p.get(kNear);
    scene.far = p.get(kFar);
    scene.hue = p.get(kHue);
    scene.frames_per_cycle = p.get(kFramesPerCycle);
    scene.seed = static_cast<unsigned>(p.get(kSeed));
    renderer_.emplace(scene);
    rig_ = synthetic_rig(scene);
    ctx.set_fps(p.get(Pace::kFps));
    ctx.end_after(p.get(Pace::kCount));
  }
  void process(Context& ctx) override {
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
  MatPool left_, right_, disparity_;
};

// source.synthetic_ar: the thesis's AR scene with exact truth (synthetic_ar.hpp): a tag
// on a table, a hand moving over it, its shadow; the default input of the applications.
class SyntheticAr : public NodeBase<SyntheticAr> {
 public:
  using Pace = Pacing<SyntheticAr>;
  static inline const Param<int> kWidth{"width"}, kHeight{"height"}, kTagId{"tag_id"},
      kFramesPerCycle{"frames_per_cycle"}, kSeed{"seed"};
  static inline const Param<double> kFocal{"focal"}, kBaseline{"baseline"}, kCameraHeight{"camera_height"},
      kTilt{"tilt"}, kTagSize{"tag_size"}, kNoise{"noise"}, kBlur{"blur"};
  static constexpr Out<cv::Mat> kLeft{0, "left"};
  static constexpr Out<cv::Mat> kRight{1, "right"};
  static constexpr Out<Rig> kRig{2, "rig"};
  static constexpr Out<cv::Mat> kDisparity{3, "disparity"};
  static constexpr Out<cv::Mat> kHandMask{4, "hand_mask"};
  static constexpr Out<Spheres3d> kHand{5, "hand"};
  static constexpr Out<Markers> kMarker{6, "marker"};
  static NodeSpec spec() {
    NodeSpec s("source.synthetic_ar",
               "Synthetic stereo AR scene: an AprilTag on a table, a hand moving over it, its shadow; with truth");
    s.output(kLeft, "image.bgr8", "left image")
        .output(kRight, "image.bgr8", "right image")
        .output(kRig, "rig", "the rig (rectified, no distortion)")
        .output(kDisparity, "disparity", "true left disparity")
        .output(kHandMask, "mask", "true hand pixels of the left view")
        .output(kHand, "spheres3d", "the hand's true bounding sphere, left camera frame (none while out of view)")
        .output(kMarker, "markers", "the tag's true corners and pose (none while the hand or its shadow covers it)");
    Pace::declare(s, 300)
        .param(kWidth, 640, "image width").range(64, 4096).unit("px")
        .param(kHeight, 480, "image height").range(48, 4096).unit("px")
        .param(kFocal, 500.0, "focal length").range(10, 10000).unit("px")
        .param(kBaseline, 0.06, "distance between the cameras").range(0.001, 10).unit("m")
        .param(kCameraHeight, 0.5, "the left camera's height above the table").range(0.1, 10).unit("m")
        .param(kTilt, 40.0, "how far below the horizontal the cameras look").range(10, 90).unit("deg")
        .param(kTagId, 0, "tag36h11 id of the tag").range(0, 586)
        .param(kTagSize, 0.08, "the tag's black square edge").range(0.01, 1).unit("m")
        .param(kNoise, 2.0, "sensor noise, standard deviation").range(0, 50)
        .param(kBlur, 0.8, "lens blur, Gaussian sigma (0 = none)").range(0, 5).unit("px")
        .param(kFramesPerCycle, 300, "frames for one pass of the hand's path").range(30, 100000)
        .param(kSeed, 7, "texture and noise seed").range(0, 1 << 30);
    return s;
  }
  static SyntheticArOptions options(const Params& p) {
    SyntheticArOptions o;
    o.size = {p.get(kWidth), p.get(kHeight)};
    o.focal = p.get(kFocal);
    o.baseline = p.get(kBaseline);
    o.camera_height = p.get(kCameraHeight);
    o.tilt_deg = p.get(kTilt);
    o.tag_id = p.get(kTagId);
    o.tag_size = p.get(kTagSize);
    o.noise = p.get(kNoise);
    o.blur = p.get(kBlur);
    o.frames_per_cycle = p.get(kFramesPerCycle);
    o.seed = static_cast<unsigned>(p.get(kSeed));
    return o;
  }
  void open(const Params& p, OpenContext& ctx) override {
    renderer_ = std::make_unique<SyntheticArRenderer>(options(p));
    ctx.set_fps(p.get(Pace::kFps));
    ctx.end_after(p.get(Pace::kCount));
  }
  void process(Context& ctx) override {
    const cv::Size size = renderer_->options().size;
    // An AR application reads the left view alone: the right one and the truth are 40 to
    // 66 % of the frame's cost (bench_io BM_SyntheticAr/1 vs /0).
    const SyntheticArParts parts{.right = ctx.connected(kRight),
                                 .truth = ctx.connected(kDisparity) || ctx.connected(kHandMask) ||
                                          ctx.connected(kHand) || ctx.connected(kMarker)};
    SyntheticArFrame frame;
    frame.left = left_.acquire(size, CV_8UC3);
    if (parts.right) frame.right = right_.acquire(size, CV_8UC3);
    if (parts.truth) {
      frame.disparity = disparity_.acquire(size, CV_32F);
      frame.hand_mask = mask_.acquire(size, CV_8UC1);
    }
    renderer_->render(ctx.seq(), frame, parts);
    ctx.emit(kLeft, frame.left);
    if (parts.right) ctx.emit(kRight, frame.right);
    ctx.emit(kRig, renderer_->rig());
    if (parts.truth) {
      ctx.emit(kDisparity, frame.disparity);
      ctx.emit(kHandMask, frame.hand_mask);
      ctx.emit(kHand, frame.hand_seen ? Spheres3d{frame.hand} : Spheres3d{});
      ctx.emit(kMarker, frame.tag_seen ? Markers{renderer_->tag()} : Markers{});
    }
  }

 private:
  std::unique_ptr<SyntheticArRenderer> renderer_;
  MatPool left_, right_, disparity_, mask_;
};

}  // namespace

SyntheticArOptions synthetic_ar_options(const Params& params) { return SyntheticAr::options(params); }

void register_io_sources(Registry& registry) {
  registry.add<Counter>();
  registry.add<TestPatternSource>();
  registry.add<Images>();
  registry.add<StereoImages>();
  registry.add<Video>();
  registry.add<SyntheticStereo>();
  registry.add<SyntheticAr>();
  registry.add<Camera>();
}

}  // namespace mxr
