// source.v4l2 without a camera: YUYV / GREY / MJPEG buffers converted (against an
// independent BT.601 encoder and OpenCV), control names and the controls param, what a
// device offers as text, and the errors for a missing device and a file that is not one.
#include <doctest/doctest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/io/v4l2_format.hpp"
#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"
#include "runtime/node_runner.hpp"
#include "tests/support/error_of.hpp"

namespace {

using mxr::testing::error_of;

using namespace mxr::v4l2;
using mxr::json;

std::uint8_t clamp8(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

// BT.601 studio range (Y 16..235, Cb/Cr 16..240), as UVC cameras send YUYV: each pixel
// pair shares the mean of its two pixels' chroma. Rows are `stride` bytes apart; padding 0x5a.
std::vector<std::uint8_t> yuyv_of(const cv::Mat& bgr, std::size_t stride) {
  std::vector<std::uint8_t> out(stride * static_cast<std::size_t>(bgr.rows), 0x5a);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; x += 2) {
      double cb = 0, cr = 0, luma[2];
      for (int k = 0; k < 2; ++k) {
        cv::Vec3b p = bgr.at<cv::Vec3b>(y, x + k);
        double b = p[0], g = p[1], r = p[2];
        luma[k] = 16 + (65.481 * r + 128.553 * g + 24.966 * b) / 255;
        cb += (128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255) / 2;
        cr += (128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255) / 2;
      }
      std::uint8_t* o = out.data() + static_cast<std::size_t>(y) * stride + static_cast<std::size_t>(x) * 2;
      o[0] = clamp8(luma[0]);
      o[1] = clamp8(cb);
      o[2] = clamp8(luma[1]);
      o[3] = clamp8(cr);
    }
  }
  return out;
}

// Colour patches 8 px wide, so no pixel pair straddles two colours.
cv::Mat patches(cv::Size size) {
  cv::Mat m(size, CV_8UC3);
  cv::RNG rng(3);
  for (int y = 0; y < size.height; y += 8)
    for (int x = 0; x < size.width; x += 8)
      m(cv::Rect(x, y, std::min(8, size.width - x), std::min(8, size.height - y)))
          .setTo(cv::Scalar(rng.uniform(30, 226), rng.uniform(30, 226), rng.uniform(30, 226)));
  return m;
}

TEST_CASE("v4l2: YUYV becomes the BGR it was encoded from, as cv::cvtColor gives it, at any line stride") {
  cv::Size size(64, 48);
  cv::Mat truth = patches(size);
  std::vector<std::uint8_t> packed = yuyv_of(truth, 128), padded = yuyv_of(truth, 160);
  cv::Mat out;
  REQUIRE(convert_frame(CaptureFormat::Yuyv, packed.data(), packed.size(), size, 128, out) == "");
  CHECK(out.type() == CV_8UC3);
  CHECK(out.size() == size);
  CHECK(cv::norm(out, truth, cv::NORM_INF) <= 3);  // 8-bit rounding, twice
  cv::Mat reference;
  cv::cvtColor(cv::Mat(size, CV_8UC2, packed.data()), reference, cv::COLOR_YUV2BGR_YUYV);
  CHECK(cv::norm(out, reference, cv::NORM_INF) == 0);

  cv::Mat strided;
  REQUIRE(convert_frame(CaptureFormat::Yuyv, padded.data(), padded.size(), size, 160, strided) == "");
  CHECK(cv::norm(strided, out, cv::NORM_INF) == 0);

  // The buffer is kept when it already fits.
  const std::uint8_t* before = out.data;
  REQUIRE(convert_frame(CaptureFormat::Yuyv, packed.data(), packed.size(), size, 128, out) == "");
  CHECK(out.data == before);
}

TEST_CASE("v4l2: a short or narrow buffer is an error saying how many bytes, never a read past it") {
  std::vector<std::uint8_t> bytes(640 * 2 * 479);
  cv::Mat out;
  CHECK(convert_frame(CaptureFormat::Yuyv, bytes.data(), bytes.size(), {640, 480}, 1280, out) ==
        "a 640x480 YUYV frame of 613120 bytes, 614400 needed");
  CHECK(convert_frame(CaptureFormat::Grey, bytes.data(), bytes.size(), {640, 480}, 600, out) ==
        "a line of 600 bytes, less than 640");
}

TEST_CASE("v4l2: GREY is copied row by row out of the driver's buffer") {
  cv::Mat truth(30, 40, CV_8UC1);
  cv::randu(truth, 0, 256);
  std::vector<std::uint8_t> buf(48 * 30, 7);
  for (int y = 0; y < 30; ++y) std::memcpy(buf.data() + y * 48, truth.ptr(y), 40);
  cv::Mat out;
  REQUIRE(convert_frame(CaptureFormat::Grey, buf.data(), buf.size(), {40, 30}, 48, out) == "");
  CHECK(out.type() == CV_8UC1);
  CHECK(cv::norm(out, truth, cv::NORM_INF) == 0);
  CHECK(out.data != buf.data());  // the driver gets its buffer back
}

TEST_CASE("v4l2: MJPEG decodes as cv::imdecode does; a wrong size or broken data is an error") {
  // A smooth scene, as a camera sees one: JPEG's 4:2:0 chroma would smear 8 px patches.
  cv::Mat truth(64, 96, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) truth.at<cv::Vec3b>(y, x) = cv::Vec3b(40 + x, 60 + 2 * y, 200 - x);
  std::vector<std::uint8_t> jpeg;
  REQUIRE(cv::imencode(".jpg", truth, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  cv::Mat out;
  REQUIRE(convert_frame(CaptureFormat::Mjpeg, jpeg.data(), jpeg.size(), {96, 64}, 0, out) == "");
  CHECK(out.type() == CV_8UC3);
  CHECK(cv::norm(out, cv::imdecode(jpeg, cv::IMREAD_COLOR), cv::NORM_INF) == 0);
  CHECK(cv::PSNR(out, truth) > 35);

  CHECK(convert_frame(CaptureFormat::Mjpeg, jpeg.data(), jpeg.size(), {640, 480}, 0, out) ==
        "an MJPEG frame of 96x64, not the 640x480 asked for");
  std::vector<std::uint8_t> junk(500, 0x42);
  CHECK(convert_frame(CaptureFormat::Mjpeg, junk.data(), junk.size(), {96, 64}, 0, out) ==
        "an MJPEG frame of 500 bytes that does not start as a JPEG (FF D8 FF)");
  // What OpenCV would give GDCM, which aborts on it, never reaches imdecode.
  std::copy_n("DICM", 4, junk.begin() + 128);
  CHECK(convert_frame(CaptureFormat::Mjpeg, junk.data(), junk.size(), {96, 64}, 0, out) ==
        "an MJPEG frame of 500 bytes that does not start as a JPEG (FF D8 FF)");
  std::copy_n(jpeg.begin(), 3, junk.begin());
  CHECK(convert_frame(CaptureFormat::Mjpeg, junk.data(), junk.size(), {96, 64}, 0, out) ==
        "an MJPEG frame of 500 bytes that does not decode");
  CHECK(convert_frame(CaptureFormat::Mjpeg, junk.data(), 0, {96, 64}, 0, out) == "an empty MJPEG frame");
}

TEST_CASE("v4l2: control names as v4l2-ctl writes them") {
  CHECK(control_name("Exposure, Auto") == "exposure_auto");
  CHECK(control_name("Exposure (Absolute)") == "exposure_absolute");
  CHECK(control_name("White Balance Temperature, Auto") == "white_balance_temperature_auto");
  CHECK(control_name("Pan/Tilt Reset") == "pan_tilt_reset");
  CHECK(control_name("  Gain ") == "gain");
  CHECK(control_name("Power Line Frequency") == "power_line_frequency");
  CHECK(control_name("exposure_auto") == "exposure_auto");
}

TEST_CASE("v4l2: the controls param, in the order written; each mistake named") {
  auto r = parse_controls(json::parse(R"({"exposure_auto": 1, "exposure_absolute": 120, "focus_auto": false})"));
  REQUIRE(r.size() == 3);
  CHECK(r[0].name == "exposure_auto");
  CHECK(r[0].value == 1);
  CHECK(r[1].name == "exposure_absolute");
  CHECK(r[1].value == 120);
  CHECK(r[2].value == 0);
  CHECK(error_of([] { parse_controls(json::array({1})); }) ==
        "controls: expected an object of control name: integer, got [1]");
  CHECK(error_of([] { parse_controls(json{{"Exposure Auto", 1}}); }) ==
        "controls: 'Exposure Auto' is not a control name as v4l2-ctl writes them (lower case, underscores): did you "
        "mean 'exposure_auto'?");
  CHECK(error_of([] { parse_controls(json{{"gain", 1.5}}); }) == "controls: 'gain' expects an integer or a boolean, got 1.5");
  CHECK(error_of([] { parse_controls(json{{"gain", "high"}}); }) ==
        "controls: 'gain' expects an integer or a boolean, got \"high\"");
}

// What a typical UVC camera reports (after control_name).
std::vector<ControlInfo> uvc_controls() {
  ControlInfo brightness{0x00980900, "brightness", ControlInfo::Kind::Integer, -64, 64, 1, 0, {}, false};
  ControlInfo wb_auto{0x0098090c, "white_balance_temperature_auto", ControlInfo::Kind::Boolean, 0, 1, 1, 1, {}, false};
  ControlInfo wb{0x0098091a, "white_balance_temperature", ControlInfo::Kind::Integer, 2800, 6500, 10, 4600, {}, false};
  ControlInfo exp_auto{0x009a0901, "exposure_auto", ControlInfo::Kind::Menu, 0, 3, 1, 3,
                       {{1, "Manual Mode"}, {3, "Aperture Priority Mode"}}, false};
  ControlInfo exp{0x009a0902, "exposure_absolute", ControlInfo::Kind::Integer, 3, 2047, 1, 250, {}, false};
  ControlInfo status{0x009a0903, "exposure_status", ControlInfo::Kind::Integer, 0, 1, 1, 0, {}, true};
  return {brightness, wb_auto, wb, exp_auto, exp, status};
}

TEST_CASE("v4l2: controls matched to the device's, with ranges, steps, menus and read-only checked") {
  auto settings = resolve_controls(
      parse_controls(json::parse(R"({"exposure_auto": 1, "exposure_absolute": 120, "white_balance_temperature_auto": 0,
                                     "white_balance_temperature": 4000})")),
      uvc_controls());
  REQUIRE(settings.size() == 4);
  CHECK(settings[0].id == 0x009a0901);
  CHECK(settings[1].id == 0x009a0902);
  CHECK(settings[1].value == 120);
  CHECK(settings[3].id == 0x0098091a);

  std::string e = error_of([] {
    resolve_controls(parse_controls(json::parse(
                         R"({"exposure_auto": 2, "exposure_absolute": 5000, "gamma": 3, "exposure_status": 1,
                             "white_balance_temperature": 4005})")),
                     uvc_controls());
  });
  CHECK(e == "controls:\n"
             "  'exposure_auto' has no menu item 2\n"
             "  'exposure_absolute' takes 3..2047, got 5000\n"
             "  'gamma': the device has no such control\n"
             "  'exposure_status' is read-only\n"
             "  'white_balance_temperature' takes steps of 10 from 2800, got 4005\n"
             "the device's controls:\n"
             "  brightness (int) -64..64 default 0\n"
             "  white_balance_temperature_auto (bool) 0..1 default 1\n"
             "  white_balance_temperature (int) 2800..6500 step 10 default 4600\n"
             "  exposure_auto (menu) 1: Manual Mode, 3: Aperture Priority Mode default 3\n"
             "  exposure_absolute (int) 3..2047 default 250\n"
             "  exposure_status (int) 0..1 default 0 read-only");
}

std::vector<FormatOffer> webcam_offers() {
  SizeOffer vga{640, 640, 1, 480, 480, 1, {30, 15}, 0, 0};
  SizeOffer hd{1280, 1280, 1, 720, 720, 1, {10}, 0, 0};
  SizeOffer mj{1280, 1280, 1, 720, 720, 1, {30, 60}, 0, 0};
  return {{0x56595559 /* YUYV */, "YUYV 4:2:2", {vga, hd}}, {0x47504a4d /* MJPG */, "Motion-JPEG", {mj}}};
}

TEST_CASE("v4l2: a request the device cannot meet is answered with everything it offers") {
  auto offers = webcam_offers();
  CHECK(check_request(offers, {CaptureFormat::Yuyv, {640, 480}, 30}) == "");
  CHECK(check_request(offers, {CaptureFormat::Yuyv, {640, 480}, 0}) == "");
  CHECK(check_request(offers, {CaptureFormat::Mjpeg, {1280, 720}, 60}) == "");
  const std::string offered =
      "; it offers:\n"
      "  YUYV (YUYV 4:2:2)\n"
      "    640x480 at 30, 15 fps\n"
      "    1280x720 at 10 fps\n"
      "  MJPG (Motion-JPEG)\n"
      "    1280x720 at 30, 60 fps";
  CHECK(check_request(offers, {CaptureFormat::Yuyv, {1280, 720}, 30}) ==
        "the device offers no YUYV 1280x720 at 30 fps" + offered);
  CHECK(check_request(offers, {CaptureFormat::Mjpeg, {640, 480}, 30}) == "the device offers no MJPEG at 640x480" + offered);
  CHECK(check_request(offers, {CaptureFormat::Grey, {640, 480}, 30}) == "the device offers no GREY (GREY) capture" + offered);

  SizeOffer range{16, 1920, 16, 16, 1080, 8, {}, 1, 90};
  std::vector<FormatOffer> stepwise{{0x59455247 /* GREY */, "8-bit Greyscale", {range}}};
  CHECK(check_request(stepwise, {CaptureFormat::Grey, {640, 480}, 60}) == "");
  CHECK(check_request(stepwise, {CaptureFormat::Grey, {641, 480}, 60}) ==
        "the device offers no GREY at 641x480; it offers:\n  GREY (8-bit Greyscale)\n"
        "    16..1920 (step 16) x 16..1080 (step 8) at 1..90 fps");
}

TEST_CASE("source.v4l2: a missing device and a file that is no device are errors at open naming it") {
  CHECK(error_of([] {
          mxr::NodeRunner r(mxr::builtin_registry(), "source.v4l2", json{{"device", "/dev/video-nonexistent"}});
        }) == "cannot open /dev/video-nonexistent: No such file or directory");
  CHECK(error_of([] { mxr::NodeRunner r(mxr::builtin_registry(), "source.v4l2", json{{"device", "/dev/null"}}); }) ==
        "/dev/null is not a V4L2 device (VIDIOC_QUERYCAP: Inappropriate ioctl for device)");
}

TEST_CASE("source.v4l2: a bad controls param is a load error at its place in the graph file") {
  std::string text = R"({"format": "mxr.graph", "version": 1,
"nodes": [{"id": "cam", "type": "source.v4l2", "params": {"controls": {"Exposure Auto": 1}}},
          {"id": "out", "type": "sink.null"}],
"edges": [{"from": "cam.image", "to": "out.in"}]})";
  std::string e = error_of([&] { mxr::load_graph_text(text, "cam.json", mxr::builtin_registry()); });
  CHECK(e.find("cam.json:2:71: /nodes/0/params/controls") != std::string::npos);
  CHECK(e.find("did you mean 'exposure_auto'?") != std::string::npos);
}

TEST_CASE("graphrun: a graph on a missing camera fails at open, naming node and device" * doctest::timeout(60)) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("mxr_test_v4l2_" + std::to_string(getpid()));
  fs::create_directories(dir);
  fs::path graph = dir / "cam.json", err = dir / "stderr";
  std::ofstream(graph) << R"({"format": "mxr.graph", "version": 1,
"nodes": [{"id": "cam", "type": "source.v4l2", "params": {"device": "/dev/video-nonexistent"}},
          {"id": "out", "type": "sink.null"}],
"edges": [{"from": "cam.image", "to": "out.in"}]})";
  std::string cmd = std::string(GRAPHRUN) + " run " + graph.string() + " 2>" + err.string();
  int status = std::system(cmd.c_str());
  std::ifstream in(err);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  fs::remove_all(dir);
  INFO(text);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 1);  // graphrun: 1 = failed at open or run, 2 = invalid graph
  CHECK(text.find("'cam' (source.v4l2)") != std::string::npos);
  CHECK(text.find("cannot open /dev/video-nonexistent: No such file or directory") != std::string::npos);
}

TEST_CASE("docs/cameras: the README's camera graphs validate (running them needs the cameras)") {
  for (const char* f : {"docs/cameras/depth_two_cameras.json", "docs/cameras/depth_side_by_side.json"}) {
    CAPTURE(f);
    std::ifstream in(f);
    REQUIRE(in.good());
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(error_of([&] { mxr::load_graph_text(text, f, mxr::builtin_registry()); }) == "");
  }
}

}  // namespace
