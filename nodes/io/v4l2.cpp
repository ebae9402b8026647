#include "nodes/io/v4l2.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/select.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <system_error>

#include "nodes/mat_pool.hpp"
#include "runtime/log.hpp"
#include "runtime/node.hpp"

namespace mxr::v4l2 {
namespace {

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do r = ioctl(fd, request, arg);
  while (r == -1 && errno == EINTR);
  return r;
}

std::string errno_text(int err) { return std::system_category().message(err); }

Nanos steady_now() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Device::Device(std::string path) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw Error("cannot open " + path_ + ": " + errno_text(errno));
  v4l2_capability cap{};
  if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) {
    int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw Error(path_ + " is not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text(err) + ")");
  }
  card_ = reinterpret_cast<const char*>(cap.card);
  driver_ = reinterpret_cast<const char*>(cap.driver);
  std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  std::string lack;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) lack = "video capture";
  else if (!(caps & V4L2_CAP_STREAMING)) lack = "streaming (mmap) I/O";
  if (!lack.empty()) {
    ::close(fd_);
    fd_ = -1;
    throw Error(path_ + " (" + card_ + ", " + driver_ + ") does not do " + lack);
  }
}

Device::~Device() {
  if (fd_ < 0) return;
  if (streaming_) {
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctl(fd_, VIDIOC_STREAMOFF, &type);
  }
  for (const Buffer& b : buffers_) munmap(b.start, b.length);
  ::close(fd_);
}

std::string Device::what(const char* ioctl_name, int err) const {
  if (err == EBUSY)
    return path_ + " is busy (another program capturing from it?): " + ioctl_name + ": " + errno_text(err);
  return path_ + ": " + ioctl_name + ": " + errno_text(err);
}

std::vector<FormatOffer> Device::offers() const {
  std::vector<FormatOffer> out;
  v4l2_fmtdesc desc{};
  desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  for (desc.index = 0; xioctl(fd_, VIDIOC_ENUM_FMT, &desc) == 0; ++desc.index) {
    FormatOffer f;
    f.fourcc = desc.pixelformat;
    f.description = reinterpret_cast<const char*>(desc.description);
    v4l2_frmsizeenum fs{};
    fs.pixel_format = desc.pixelformat;
    for (fs.index = 0; xioctl(fd_, VIDIOC_ENUM_FRAMESIZES, &fs) == 0; ++fs.index) {
      SizeOffer o;
      if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        o.min_width = o.max_width = static_cast<int>(fs.discrete.width);
        o.min_height = o.max_height = static_cast<int>(fs.discrete.height);
      } else {
        o.min_width = static_cast<int>(fs.stepwise.min_width);
        o.max_width = static_cast<int>(fs.stepwise.max_width);
        o.step_width = static_cast<int>(fs.stepwise.step_width);
        o.min_height = static_cast<int>(fs.stepwise.min_height);
        o.max_height = static_cast<int>(fs.stepwise.max_height);
        o.step_height = static_cast<int>(fs.stepwise.step_height);
      }
      // Frame rates at the smallest size the entry covers (all of it, for a discrete one).
      v4l2_frmivalenum fi{};
      fi.pixel_format = desc.pixelformat;
      fi.width = static_cast<std::uint32_t>(o.min_width);
      fi.height = static_cast<std::uint32_t>(o.min_height);
      for (fi.index = 0; xioctl(fd_, VIDIOC_ENUM_FRAMEINTERVALS, &fi) == 0; ++fi.index) {
        if (fi.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
          if (fi.discrete.numerator > 0) o.fps.push_back(double(fi.discrete.denominator) / fi.discrete.numerator);
        } else {
          if (fi.stepwise.max.numerator > 0) o.min_fps = double(fi.stepwise.max.denominator) / fi.stepwise.max.numerator;
          if (fi.stepwise.min.numerator > 0) o.max_fps = double(fi.stepwise.min.denominator) / fi.stepwise.min.numerator;
          break;
        }
      }
      f.sizes.push_back(std::move(o));
      if (fs.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
    }
    out.push_back(std::move(f));
  }
  return out;
}

std::vector<ControlInfo> Device::controls() const {
  std::vector<ControlInfo> out;
  v4l2_query_ext_ctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
  while (xioctl(fd_, VIDIOC_QUERY_EXT_CTRL, &q) == 0) {
    std::uint32_t id = q.id;
    if (q.type != V4L2_CTRL_TYPE_CTRL_CLASS && !(q.flags & V4L2_CTRL_FLAG_DISABLED)) {
      ControlInfo c;
      c.id = id;
      c.name = control_name(q.name);
      c.min = q.minimum;
      c.max = q.maximum;
      c.step = static_cast<std::int64_t>(q.step);
      c.default_value = q.default_value;
      c.read_only = (q.flags & V4L2_CTRL_FLAG_READ_ONLY) != 0;
      switch (q.type) {
        case V4L2_CTRL_TYPE_INTEGER:
        case V4L2_CTRL_TYPE_INTEGER64: c.kind = ControlInfo::Kind::Integer; break;
        case V4L2_CTRL_TYPE_BOOLEAN: c.kind = ControlInfo::Kind::Boolean; break;
        case V4L2_CTRL_TYPE_MENU:
        case V4L2_CTRL_TYPE_INTEGER_MENU: {
          c.kind = ControlInfo::Kind::Menu;
          v4l2_querymenu m{};
          m.id = id;
          for (std::int64_t i = q.minimum; i <= q.maximum; ++i) {
            m.index = static_cast<std::uint32_t>(i);
            if (xioctl(fd_, VIDIOC_QUERYMENU, &m) != 0) continue;  // a gap in the menu
            c.menu.emplace_back(i, q.type == V4L2_CTRL_TYPE_MENU ? std::string(reinterpret_cast<const char*>(m.name))
                                                                 : std::to_string(m.value));
          }
          break;
        }
        case V4L2_CTRL_TYPE_BUTTON: c.kind = ControlInfo::Kind::Button; break;
        default: c.kind = ControlInfo::Kind::Other; break;
      }
      out.push_back(std::move(c));
    }
    q = v4l2_query_ext_ctrl{};
    q.id = id | V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
  }
  return out;
}

void Device::set_controls(const std::vector<ControlSetting>& settings) {
  for (const ControlSetting& s : settings) {
    v4l2_ext_control c{};
    c.id = s.id;
    c.value64 = s.value;
    v4l2_ext_controls cs{};
    cs.which = V4L2_CTRL_WHICH_CUR_VAL;
    cs.count = 1;
    cs.controls = &c;
    // Integer64 controls read value64; the rest read value, which shares its low bytes.
    c.value = static_cast<std::int32_t>(s.value);
    if (xioctl(fd_, VIDIOC_S_EXT_CTRLS, &cs) < 0) {
      int err = errno;
      throw Error(what("VIDIOC_S_EXT_CTRLS", err) + " setting " + s.name + " = " + std::to_string(s.value) +
                  (err == EACCES ? " (inactive: does an automatic mode control it? set that first)" : ""));
    }
  }
}

void Device::configure(const CaptureRequest& request) {
  std::vector<FormatOffer> offered = offers();
  std::string lack = check_request(offered, request);
  if (!lack.empty()) throw Error(path_ + " (" + card_ + "): " + lack);
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<std::uint32_t>(request.size.width);
  fmt.fmt.pix.height = static_cast<std::uint32_t>(request.size.height);
  fmt.fmt.pix.pixelformat = fourcc_of(request.format);
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctl(fd_, VIDIOC_S_FMT, &fmt) < 0) throw Error(what("VIDIOC_S_FMT", errno));
  cv::Size got(static_cast<int>(fmt.fmt.pix.width), static_cast<int>(fmt.fmt.pix.height));
  if (got != request.size || fmt.fmt.pix.pixelformat != fourcc_of(request.format))
    throw Error(path_ + " (" + card_ + ") set " + std::to_string(got.width) + "x" + std::to_string(got.height) + " " +
                fourcc_text(fmt.fmt.pix.pixelformat) + " when asked for " + std::to_string(request.size.width) + "x" +
                std::to_string(request.size.height) + " " + fourcc_text(fourcc_of(request.format)) +
                "; it offers:\n" + describe_offers(offered));
  size_ = got;
  std::size_t row = static_cast<std::size_t>(got.width) * (request.format == CaptureFormat::Yuyv ? 2 : 1);
  stride_ = fmt.fmt.pix.bytesperline > 0 ? fmt.fmt.pix.bytesperline : row;

  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (request.fps > 0) {
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(request.fps * 1000));
    if (xioctl(fd_, VIDIOC_S_PARM, &parm) < 0) throw Error(what("VIDIOC_S_PARM", errno));
  } else if (xioctl(fd_, VIDIOC_G_PARM, &parm) < 0) {
    throw Error(what("VIDIOC_G_PARM", errno));
  }
  const v4l2_fract& tpf = parm.parm.capture.timeperframe;
  fps_ = tpf.numerator > 0 ? double(tpf.denominator) / tpf.numerator : 0;
  if (request.fps > 0 && std::abs(fps_ - request.fps) > 0.005 * request.fps)
    throw Error(path_ + " (" + card_ + ") set " + std::to_string(fps_) + " fps when asked for " +
                std::to_string(request.fps) + "; it offers:\n" + describe_offers(offered));
}

void Device::start(int buffers) {
  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_REQBUFS, &req) < 0) throw Error(what("VIDIOC_REQBUFS", errno));
  if (req.count < 2) throw Error(path_ + ": the driver gave " + std::to_string(req.count) + " buffer(s), 2 needed");
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) throw Error(what("VIDIOC_QUERYBUF", errno));
    void* p = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) throw Error(path_ + ": mmap of buffer " + std::to_string(i) + ": " + errno_text(errno));
    buffers_.push_back({p, b.length});
    if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) throw Error(what("VIDIOC_QBUF", errno));
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMON, &type) < 0) throw Error(what("VIDIOC_STREAMON", errno));
  streaming_ = true;
}

bool Device::next(int timeout_ms, Frame& frame, std::string& why) {
  Nanos deadline = steady_now() + Nanos(timeout_ms) * 1'000'000;
  for (;;) {
    Nanos left = deadline - steady_now();
    if (left <= 0) {
      why = "no frame from " + path_ + " in " + std::to_string(timeout_ms) + " ms (unplugged or stalled?)";
      return false;
    }
    fd_set fds;
    FD_ZERO(&fds);
    FD_SET(fd_, &fds);
    timeval tv{static_cast<time_t>(left / 1'000'000'000), static_cast<suseconds_t>((left % 1'000'000'000) / 1000)};
    int r = select(fd_ + 1, &fds, nullptr, nullptr, &tv);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      why = path_ + ": select: " + errno_text(errno);
      return false;
    }
    if (r == 0) continue;  // the deadline check above reports it
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
      if (errno == EAGAIN) continue;
      int err = errno;
      why = path_ + (err == ENODEV ? " is gone (unplugged?)" : "") + ": VIDIOC_DQBUF: " + errno_text(err);
      return false;
    }
    frame.index = b.index;
    frame.data = static_cast<const std::uint8_t*>(buffers_.at(b.index).start);
    frame.bytes = b.bytesused;
    bool monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    frame.capture = monotonic ? Nanos(b.timestamp.tv_sec) * 1'000'000'000 + Nanos(b.timestamp.tv_usec) * 1000
                              : steady_now();
    if (b.flags & V4L2_BUF_FLAG_ERROR) {
      release(frame);
      continue;  // a frame the driver marks corrupt
    }
    return true;
  }
}

void Device::release(const Frame& frame) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = frame.index;
  if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) throw Error(what("VIDIOC_QBUF", errno));
}

namespace {

// source.v4l2: see v4l2.hpp.
//   outputs image  image.bgr8 (YUYV, MJPEG) or image.gray8 (GREY); capture = the driver's time
//   params  device, width, height, fps, format, controls, timeout, buffers, count
class V4l2Source : public NodeBase<V4l2Source> {
 public:
  static constexpr Out<cv::Mat> kImage{0, "image"};
  static inline const Param<std::string> kDevice{"device"};
  static inline const Param<int> kWidth{"width"}, kHeight{"height"};
  static inline const Param<double> kFps{"fps"};
  static inline const Param<CaptureFormat> kFormat{
      "format", {{"YUYV", CaptureFormat::Yuyv}, {"MJPEG", CaptureFormat::Mjpeg}, {"GREY", CaptureFormat::Grey}}};
  static inline const Param<json> kControls{"controls"};
  static inline const Param<int> kTimeout{"timeout"}, kBuffers{"buffers"};
  static inline const Param<std::int64_t> kCount{"count"};

  static NodeSpec spec() {
    NodeSpec s("source.v4l2", "A V4L2 camera: mmap capture, the driver's timestamps, controls by name");
    s.param(kDevice, std::string("/dev/video0"), "the V4L2 device node")
        .param(kWidth, 640, "frame width").range(1, 16384).unit("px")
        .param(kHeight, 480, "frame height").range(1, 16384).unit("px")
        .param(kFps, 30.0, "frame rate to ask the device for; 0 = the device's own").range(0, 1000).unit("Hz")
        .param(kFormat, CaptureFormat::Yuyv, "what the device sends: YUYV and MJPEG become BGR, GREY stays grey")
        .param(kControls, json::object(),
               "V4L2 controls by v4l2-ctl name, set in this order: {\"exposure_auto\": 1, \"exposure_absolute\": 120}")
        .check([](const json& v) {
          try {
            parse_controls(v);
          } catch (const Error& e) {
            return std::string(e.what());
          }
          return std::string();
        })
        .param(kTimeout, 2000, "the stream ends when no frame comes for this long").range(1, 600000).unit("ms")
        .param(kBuffers, 4, "mmap buffers the driver fills").range(2, 32)
        .param(kCount, -1, "frames to capture; -1 = until stopped").range(-1, std::nullopt);
    s.output_typed_by(kImage, kFormat, {{"YUYV", "image.bgr8"}, {"MJPEG", "image.bgr8"}, {"GREY", "image.gray8"}},
                      "each frame, stamped with the driver's capture time");
    return s;
  }

  void open(const Params& p, OpenContext& ctx) override {
    format_ = p.get(kFormat);
    timeout_ms_ = p.get(kTimeout);
    std::vector<ControlRequest> requests = parse_controls(p.get(kControls));
    device_ = std::make_unique<Device>(p.get(kDevice));
    device_->configure({format_, {p.get(kWidth), p.get(kHeight)}, p.get(kFps)});
    std::vector<ControlSetting> settings = resolve_controls(requests, device_->controls());
    device_->set_controls(settings);
    device_->start(p.get(kBuffers));
    ctx.end_after(p.get(kCount));
    ctx.log().info("{} ({}, {}): {}x{} {} at {} fps, {} control(s) set", device_->path(), device_->card(),
                   device_->driver(), device_->size().width, device_->size().height,
                   fourcc_text(fourcc_of(format_)), device_->fps(), settings.size());
  }

  void process(Context& ctx) override {
    for (;;) {
      Device::Frame f;
      std::string why;
      if (!device_->next(timeout_ms_, f, why)) {
        ctx.log().warn("stream ends: {}", why);
        return ctx.end_of_stream();
      }
      cv::Mat out = pool_.acquire(device_->size(), format_ == CaptureFormat::Grey ? CV_8UC1 : CV_8UC3);
      std::string bad = convert_frame(format_, f.data, f.bytes, device_->size(), device_->stride(), out);
      device_->release(f);
      if (!bad.empty()) {
        bad_frames_(ctx.log(), "{}", bad);
        continue;
      }
      ctx.emit_packet(kImage.index, Packet::make<cv::Mat>(std::move(out), ctx.seq(), f.capture));
      return;
    }
  }

  void close(Context& ctx) override {
    bad_frames_.summary(ctx.log());
    device_.reset();
  }

 private:
  std::unique_ptr<Device> device_;
  CaptureFormat format_ = CaptureFormat::Yuyv;
  int timeout_ms_ = 2000;
  MatPool pool_;
  WarnOnce bad_frames_{"a frame skipped"};
};

}  // namespace

void register_v4l2_source(Registry& registry) { registry.add<V4l2Source>(); }

}  // namespace mxr::v4l2
