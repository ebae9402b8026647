// Sinks: null, image files, a video file, and JSON lines. File sinks create their folder
// in open() and name the path in every error.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "nodes/io/image_files.hpp"
#include "nodes/io/nodes.hpp"
#include "nodes/types.hpp"

namespace mxr {
namespace {

namespace fs = std::filesystem;

void make_parent_dir(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) throw Error("cannot create folder '" + parent.string() + "': " + ec.message());
}

const cv::Mat& image_of(const Packet& p, const std::string& port_type) {
  if (!p.holds<cv::Mat>()) throw Error("expected an image, got a '" + port_type + "' packet");
  return p.get<cv::Mat>();
}

// sink.null: takes anything, keeps nothing.
class Null : public Node {
 public:
  static constexpr In<Packet> kIn{0, "in"};
  static NodeSpec spec() { return NodeSpec("sink.null", "Discards its input").input(kIn, kAnyType, "anything"); }
  void process(Context&) override {}
};

// sink.image: one file per packet, named by seq: PNG / JPEG / ... for 8-bit images;
// float images (disparity, depth) as 16-bit PNG of value * scale, or as PFM.
class ImageFiles : public NodeBase<ImageFiles> {
 public:
  static constexpr In<Packet> kIn{0, "image"};
  static inline const Param<OutputPath> kPath{"path"};
  static inline const Param<double> kScale{"scale"};
  static NodeSpec spec() {
    NodeSpec s("sink.image", "Writes one image file per packet, named by its seq");
    s.input(kIn, kAnyType, "an image: image.bgr8, image.gray8, mask, disparity, depth")
        .param(kPath, "out/frame_%06d.png", "file name: a printf pattern taking the seq")
        .check([](const json& v) { return frame_pattern_problem(v.get<std::string>(), false); })
        .param(kScale, 1.0, "float images as 16-bit PNG: stored = value * scale")
        .range(1e-6, std::nullopt);
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    pattern_ = p.get(kPath);
    scale_ = p.get(kScale);
    type_ = ctx.input_type(kIn.index);
    make_parent_dir(format_frame_path(pattern_, 0));
  }
  void process(Context& ctx) override {
    write_image(format_frame_path(pattern_, ctx.seq()), image_of(*ctx.get(kIn), type_), scale_);
  }

 private:
  std::string pattern_, type_;
  double scale_ = 1;
};

// sink.video: a video file (OpenCV videoio); opened at the first frame, whose size and
// channel count every later frame must keep.
class VideoFile : public NodeBase<VideoFile> {
 public:
  static constexpr In<Packet> kIn{0, "image"};
  static inline const Param<OutputPath> kPath{"path"};
  static inline const Param<double> kFps{"fps"};
  static inline const Param<std::string> kFourcc{"fourcc"};
  static NodeSpec spec() {
    NodeSpec s("sink.video", "Writes its frames to a video file");
    s.input(kIn, kAnyType, "image.bgr8 or image.gray8 / mask frames")
        .param(kPath, "out/video.avi", "video file; .avi (MJPG) or .mp4 (mp4v)")
        .param(kFps, 30.0, "frame rate written in the file").range(0.1, 1000).unit("Hz")
        .param(kFourcc, "", "codec; empty = by extension");
    return s;
  }
  static VideoFileOptions options(const Params& p) {
    VideoFileOptions o{p.get(kPath), p.get(kFourcc), p.get(kFps)};
    if (o.fourcc.empty()) o.fourcc = fs::path(o.path).extension() == ".mp4" ? "mp4v" : "MJPG";
    if (o.fourcc.size() != 4) throw Error("fourcc must have 4 characters (got \"" + o.fourcc + "\")");
    return o;
  }
  void open(const Params& p, OpenContext& ctx) override {
    const VideoFileOptions o = options(p);
    path_ = o.path;
    fourcc_ = o.fourcc;
    fps_ = o.fps;
    type_ = ctx.input_type(kIn.index);
    make_parent_dir(path_);
  }
  void process(Context& ctx) override {
    const cv::Mat& frame = image_of(*ctx.get(kIn), type_);
    if (frame.depth() != CV_8U || (frame.channels() != 1 && frame.channels() != 3))
      throw Error("sink.video takes 8-bit gray or BGR frames, got depth " + std::to_string(frame.depth()) +
                  " with " + std::to_string(frame.channels()) + " channels");
    if (!writer_.isOpened()) {
      size_ = frame.size();
      colour_ = frame.channels() == 3;
      int code = cv::VideoWriter::fourcc(fourcc_[0], fourcc_[1], fourcc_[2], fourcc_[3]);
      if (!writer_.open(path_, code, fps_, size_, colour_))
        throw Error("cannot open video '" + path_ + "' for writing with fourcc " + fourcc_);
    }
    if (frame.size() != size_ || (frame.channels() == 3) != colour_)
      throw Error("frame " + std::to_string(ctx.seq()) + " is " + std::to_string(frame.cols) + "x" +
                  std::to_string(frame.rows) + " but the video is " + std::to_string(size_.width) + "x" +
                  std::to_string(size_.height));
    writer_.write(frame);
  }
  void close(Context&) override { writer_.release(); }

 private:
  std::string path_, fourcc_, type_;
  double fps_ = 30;
  cv::VideoWriter writer_;
  cv::Size size_;
  bool colour_ = true;
};

// sink.jsonl: one JSON object per packet, {"seq": n, "type": "...", "value": ...}.
class JsonLines : public NodeBase<JsonLines> {
 public:
  static constexpr In<Packet> kIn{0, "in"};
  static inline const Param<OutputPath> kPath{"path"};
  static NodeSpec spec() {
    NodeSpec s("sink.jsonl", "Writes one JSON object per packet (JSON lines)");
    s.input(kIn, kAnyType, "anything with a JSON view")
        .param(kPath, "-", "output file; - = standard output");
    return s;
  }
  void open(const Params& p, OpenContext& ctx) override {
    path_ = p.get(kPath);
    type_name_ = ctx.input_type(kIn.index);
    type_ = ctx.port_type(type_name_);
    if (path_ != "-") {
      make_parent_dir(path_);
      file_.open(path_);
      if (!file_) throw Error("cannot write '" + path_ + "'");
    }
  }
  void process(Context& ctx) override {
    const Packet& p = *ctx.get(kIn);
    json line = {{"seq", p.seq()}, {"type", type_name_}};
    if (type_) line["value"] = type_->to_json(p);
    std::ostream& out = path_ == "-" ? std::cout : file_;
    out << line.dump() << '\n';
    if (!out) throw Error("cannot write '" + path_ + "'");
  }
  void close(Context&) override {
    std::ostream& out = path_ == "-" ? std::cout : file_;
    out.flush();
  }

 private:
  std::string path_, type_name_;
  const PortType* type_ = nullptr;
  std::ofstream file_;
};

}  // namespace

VideoFileOptions video_file_options(const Params& params) { return VideoFile::options(params); }

void register_io_sinks(Registry& registry) {
  registry.add<Null>();
  registry.add<ImageFiles>();
  registry.add<VideoFile>();
  registry.add<JsonLines>();
}

}  // namespace mxr
