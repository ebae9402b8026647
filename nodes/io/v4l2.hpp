// source.v4l2: direct V4L2 capture (VIDIOC_* ioctls, mmap buffers), the driver's capture
// timestamp on every packet and controls set by name, so a stereo pair of cameras can run
// on fixed exposure. The conversions and name handling are pure functions (v4l2_format.hpp).
//
//   {"id": "cam_l", "type": "source.v4l2",
//    "params": {"device": "/dev/video0", "width": 640, "height": 480, "fps": 30, "format": "YUYV",
//               "controls": {"exposure_auto": 1, "exposure_absolute": 120}}}
//   cam_l.image -> pair.left   (stereo.pair pairs two cameras by capture time)
//
// A firing waits (select, at most `timeout` ms) for the driver's next frame, so cameras
// belong in a partition of their own with a thread each (docs/cameras/*.json).
#pragma once

#include <string>
#include <vector>

#include "nodes/io/v4l2_format.hpp"
#include "runtime/packet.hpp"
#include "runtime/registry.hpp"

namespace mxr::v4l2 {

// An open capture device: opening checks it is a V4L2 capture device that streams.
// Every failure throws mxr::Error naming the device, the ioctl and the errno text.
class Device {
 public:
  explicit Device(std::string path);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  const std::string& path() const { return path_; }
  const std::string& card() const { return card_; }
  const std::string& driver() const { return driver_; }

  std::vector<FormatOffer> offers() const;
  std::vector<ControlInfo> controls() const;
  void set_controls(const std::vector<ControlSetting>& settings);
  // Sets format, size and frame rate, or throws listing what the device offers.
  void configure(const CaptureRequest& request);
  double fps() const { return fps_; }
  void start(int buffers);

  struct Frame {
    const std::uint8_t* data = nullptr;
    std::size_t bytes = 0;
    Nanos capture = 0;  // the driver's timestamp, on the steady clock when the driver says so
    std::uint32_t index = 0;
  };
  // The next frame, waiting at most `timeout_ms`. false, with `why` set, when none came in
  // time or the device is gone (unplugged: ENODEV).
  bool next(int timeout_ms, Frame& frame, std::string& why);
  // Hands the frame's buffer back to the driver.
  void release(const Frame& frame);

  cv::Size size() const { return size_; }
  std::size_t stride() const { return stride_; }

 private:
  std::string what(const char* ioctl_name, int err) const;

  std::string path_, card_, driver_;
  int fd_ = -1;
  struct Buffer {
    void* start = nullptr;
    std::size_t length = 0;
  };
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
  cv::Size size_;
  std::size_t stride_ = 0;
  double fps_ = 0;
};

void register_v4l2_source(Registry& registry);

}  // namespace mxr::v4l2
