// io nodes through NodeRunner and the scheduler: sources, sinks, file round trips, and
// the errors a user meets with missing or broken files.
#include <doctest/doctest.h>

#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <set>
#include <vector>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <unistd.h>

#include "nodes/io/image_files.hpp"
#include "nodes/io/synthetic_stereo.hpp"
#include "nodes/mat_pool.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/graph.hpp"
#include "runtime/node_runner.hpp"
#include "runtime/scheduler.hpp"

using namespace mxr;
namespace fs = std::filesystem;

namespace {

const Registry& io_registry() {
  static const Registry r = [] {
    Registry reg;
    register_vision_types(reg.port_types());
    register_io_nodes(reg);
    register_util_nodes(reg);
    return reg;
  }();
  return r;
}

// A fresh folder under the build's temp space for one test.
fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("mxr_test_io_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string open_error(const json& doc) {
  Graph g = load_graph_text(doc.dump(), "g.json", io_registry());
  Scheduler s(g);
  try {
    s.open();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

json one_source_graph(const std::string& type, json params) {
  return {{"format", "mxr.graph"},
          {"version", 1},
          {"nodes", {{{"id", "src"}, {"type", type}, {"params", params}}, {{"id", "out"}, {"type", "sink.null"}}}},
          {"edges", {{{"from", "src.image"}, {"to", "out.in"}}}}};
}

}  // namespace

TEST_CASE("source.counter emits count values, then ends") {
  NodeRunner r(io_registry(), "source.counter", {{"count", 3}, {"start", 10}});
  r.run(10);
  const auto& out = r.outputs("value");
  REQUIRE(out.size() == 3);
  CHECK(out[2].get<std::int64_t>() == 12);
  CHECK(out[2].seq() == 2);
  CHECK(r.ended());
  CHECK(r.length() == 3);
}

TEST_CASE("source.test_pattern: bars have the EBU colours, frames are a function of n") {
  NodeRunner bars(io_registry(), "source.test_pattern", {{"pattern", "bars"}, {"width", 80}, {"height", 8}, {"count", 2}});
  bars.run(2);
  const cv::Mat& f = bars.output<cv::Mat>("image", 0);
  CHECK(f.at<cv::Vec3b>(4, 0) == cv::Vec3b(191, 191, 191));
  CHECK(f.at<cv::Vec3b>(4, 15) == cv::Vec3b(0, 191, 191));  // yellow
  CHECK(f.at<cv::Vec3b>(4, 79) == cv::Vec3b(0, 0, 0));
  CHECK(bars.output<cv::Mat>("image", 1).data == f.data);  // a still frame is shared, not redrawn

  NodeRunner a(io_registry(), "source.test_pattern", {{"pattern", "ball"}, {"width", 64}, {"height", 48}});
  NodeRunner b(io_registry(), "source.test_pattern", {{"pattern", "ball"}, {"width", 64}, {"height", 48}});
  a.run(5);
  b.run(5);
  CHECK(cv::norm(a.output<cv::Mat>("image", 4), b.output<cv::Mat>("image", 4), cv::NORM_INF) == 0);
  CHECK(cv::norm(a.output<cv::Mat>("image", 0), a.output<cv::Mat>("image", 4), cv::NORM_INF) > 0);
}

TEST_CASE("sink.image then source.images: 8-bit PNGs round-trip exactly") {
  fs::path dir = scratch("png");
  NodeRunner src(io_registry(), "source.test_pattern", {{"pattern", "noise"}, {"width", 32}, {"height", 24}});
  src.run(3);
  NodeRunner sink(io_registry(), "sink.image", {{"path", (dir / "f_%03d.png").string()}});
  for (const Packet& p : src.outputs("image")) sink.push("image", p);
  sink.run();
  CHECK(fs::exists(dir / "f_002.png"));
  NodeRunner back(io_registry(), "source.images", {{"pattern", (dir / "f_*.png").string()}});
  back.run(5);
  REQUIRE(back.outputs("image").size() == 3);
  CHECK(back.ended());
  for (int i = 0; i < 3; ++i)
    CHECK(cv::norm(back.output<cv::Mat>("image", i), src.output<cv::Mat>("image", i), cv::NORM_INF) == 0);
  // The printf form finds the same files.
  NodeRunner printf_form(io_registry(), "source.images", {{"pattern", (dir / "f_%03d.png").string()}});
  printf_form.run(5);
  CHECK(printf_form.outputs("image").size() == 3);
}

TEST_CASE("MatPool: steady state allocates nothing; after a burst it returns to what is held at once and a spare") {
  MatPool pool;
  const cv::Size vga(640, 480);
  std::deque<cv::Mat> downstream;  // a queue that holds the last two frames
  std::set<const uchar*> buffers;
  for (int i = 0; i < 1000; ++i) {
    downstream.push_back(pool.acquire(vga, CV_8UC3));
    buffers.insert(downstream.back().data);
    if (downstream.size() > 2) downstream.pop_front();
  }
  CHECK(pool.size() == 3);
  CHECK(buffers.size() == 3);
  // A stalled consumer: 12 frames held at once.
  std::vector<cv::Mat> stalled;
  for (int i = 0; i < 12; ++i) stalled.push_back(pool.acquire(vga, CV_8UC3));
  CHECK(pool.size() == 14);  // one was free
  std::set<const uchar*> held;
  for (const cv::Mat& m : stalled) held.insert(m.data);
  CHECK(held.size() == 12);
  // Still held: never handed out again.
  for (int i = 0; i < 300; ++i) {
    downstream.push_back(pool.acquire(vga, CV_8UC3));
    CHECK(held.count(downstream.back().data) == 0);
    if (downstream.size() > 2) downstream.pop_front();
  }
  stalled.clear();
  for (int i = 0; i < 2 * MatPool::kWindow; ++i) {
    downstream.push_back(pool.acquire(vga, CV_8UC3));
    if (downstream.size() > 2) downstream.pop_front();
  }
  CHECK(pool.size() == 4);  // the three in use and a spare
}

TEST_CASE("source.images: a looped sequence is decoded once and its frames shared") {
  fs::path dir = scratch("loop");
  NodeRunner src(io_registry(), "source.test_pattern", {{"pattern", "noise"}, {"width", 32}, {"height", 24}});
  src.run(2);
  NodeRunner sink(io_registry(), "sink.image", {{"path", (dir / "f_%03d.png").string()}});
  for (const Packet& p : src.outputs("image")) sink.push("image", p);
  sink.run();
  NodeRunner looped(io_registry(), "source.images",
                    {{"pattern", (dir / "f_*.png").string()}, {"loop", true}, {"count", 6}});
  looped.run(10);
  REQUIRE(looped.outputs("image").size() == 6);
  for (int i = 0; i < 6; ++i) {
    CAPTURE(i);
    const cv::Mat frame = looped.output<cv::Mat>("image", i);
    CHECK(cv::norm(frame, src.output<cv::Mat>("image", i % 2), cv::NORM_INF) == 0);
    if (i >= 2) CHECK(frame.data == looped.output<cv::Mat>("image", i - 2).data);
  }
  CHECK(looped.output<cv::Mat>("image", 0).data != looped.output<cv::Mat>("image", 1).data);
}

TEST_CASE("float disparity: 16-bit PNG with scale, and PFM, keep values and invalid pixels") {
  fs::path dir = scratch("disp");
  cv::Mat d(4, 5, CV_32F, cv::Scalar(12.25f));
  d.at<float>(1, 2) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(3, 4) = 63.5f;
  write_image((dir / "d.png").string(), d, 4.0);
  cv::Mat png = read_image((dir / "d.png").string(), PixelFormat::Disparity, 4.0);
  CHECK(png.at<float>(0, 0) == 12.25f);
  CHECK(png.at<float>(3, 4) == 63.5f);
  CHECK(std::isnan(png.at<float>(1, 2)));
  write_image((dir / "d.pfm").string(), d);
  cv::Mat pfm = read_pfm((dir / "d.pfm").string());
  CHECK(pfm.at<float>(3, 4) == 63.5f);
  CHECK(std::isnan(pfm.at<float>(1, 2)));
  CHECK(pfm.at<float>(0, 0) == 12.25f);
}

TEST_CASE("missing, empty and corrupt files are errors naming the node and the path" * doctest::timeout(60)) {
  fs::path dir = scratch("bad");
  CHECK(open_error(one_source_graph("source.images", {{"pattern", (dir / "*.png").string()}})) ==
        "node 'src' (source.images): no files match '" + (dir / "*.png").string() + "'");
  std::ofstream(dir / "empty.png").close();
  {
    std::ofstream junk(dir / "junk.png");
    junk << "not a png at all";
  }
  auto run_error = [&](const std::string& file) {
    NodeRunner r(io_registry(), "source.images", {{"pattern", (dir / file).string()}});
    try {
      r.run();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(run_error("empty.png") == "file '" + (dir / "empty.png").string() + "' is empty");
  CHECK(run_error("junk.png") == "'" + (dir / "junk.png").string() + "' is not an image OpenCV can read");
  {
    // OpenCV would hand this to GDCM, whose assertion aborted the process (found by fuzz_png).
    std::ofstream dicom(dir / "dicom.png", std::ios::binary);
    dicom << std::string(128, '\0') << "DICM" << std::string(16, 'x');
  }
  CHECK(run_error("dicom.png") ==
        "'" + (dir / "dicom.png").string() + "' is a DICOM file (\"DICM\" at byte 128), which mxr does not read");
  CHECK(open_error(one_source_graph("source.video", {{"path", "no/such.avi"}})) ==
        "node 'src' (source.video): video file 'no/such.avi' does not exist");
  CHECK(open_error(one_source_graph("source.camera", {{"device", "/dev/no_such_camera"}})) ==
        "node 'src' (source.camera): cannot open camera '/dev/no_such_camera'");
}

TEST_CASE("sink.video writes a file that reads back frame for frame" * doctest::timeout(60)) {
  fs::path dir = scratch("video");
  std::string path = (dir / "v.avi").string();
  json doc = {{"format", "mxr.graph"},
              {"version", 1},
              {"nodes",
               {{{"id", "src"}, {"type", "source.test_pattern"}, {"params", {{"width", 64}, {"height", 48}, {"count", 12}}}},
                {{"id", "out"}, {"type", "sink.video"}, {"params", {{"path", path}}}}}},
              {"edges", {{{"from", "src.image"}, {"to", "out.image"}}}}};
  Graph g = load_graph_text(doc.dump(), "g.json", io_registry());
  Scheduler s(g);
  s.open();
  s.run();
  cv::VideoCapture cap(path);
  REQUIRE(cap.isOpened());
  int frames = 0;
  for (cv::Mat f; cap.read(f);) {
    CHECK(f.size() == cv::Size(64, 48));
    ++frames;
  }
  CHECK(frames == 12);
}

TEST_CASE("source.video: frames held downstream keep their pixels while later ones are read" * doctest::timeout(60)) {
  // The node decodes into pooled buffers: a buffer still referenced must never be reused.
  fs::path dir = scratch("video_pool");
  std::string path = (dir / "v.avi").string();
  {
    cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, {64, 48});
    REQUIRE(w.isOpened());
    for (int i = 0; i < 6; ++i) w.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(30 + 40 * i)));
  }
  NodeRunner r(io_registry(), "source.video", {{"path", path}});
  r.run(6);
  REQUIRE(r.outputs("image").size() == 6);
  for (int i = 0; i < 6; ++i) {
    const cv::Mat& f = r.output<cv::Mat>("image", i);
    CAPTURE(i);
    CHECK(std::abs(cv::mean(f)[0] - (30 + 40 * i)) < 3);  // MJPG is lossy
  }
}

TEST_CASE("sink.jsonl writes one line per packet with seq, type and value" * doctest::timeout(60)) {
  fs::path dir = scratch("jsonl");
  std::string path = (dir / "out.jsonl").string();
  json doc = {{"format", "mxr.graph"},
              {"version", 1},
              {"nodes", {{{"id", "src"}, {"type", "source.counter"}, {"params", {{"count", 3}}}},
                         {{"id", "out"}, {"type", "sink.jsonl"}, {"params", {{"path", path}}}}}},
              {"edges", {{{"from", "src.value"}, {"to", "out.in"}}}}};
  Graph g = load_graph_text(doc.dump(), "g.json", io_registry());
  Scheduler s(g);
  s.open();
  s.run();
  std::ifstream in(path);
  std::vector<json> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  REQUIRE(lines.size() == 3);
  CHECK(lines[2] == json({{"seq", 2}, {"type", "int"}, {"value", 2}}));
}

TEST_CASE("source.synthetic_stereo: views agree with the true disparity") {
  NodeRunner r(io_registry(), "source.synthetic_stereo", {{"width", 320}, {"height", 240}, {"count", 2}});
  r.run(2);
  const cv::Mat& left = r.output<cv::Mat>("left", 1);
  const cv::Mat& right = r.output<cv::Mat>("right", 1);
  const cv::Mat& disp = r.output<cv::Mat>("disparity", 1);
  const Rig& rig = r.output<Rig>("rig", 1);
  const Sphere3d& ball = r.output<Spheres3d>("truth", 1).at(0);
  CHECK(rig.focal() == 500.0);
  CHECK(rig.baseline() == doctest::Approx(0.06));
  // The wall is at 2 m: d = f B / Z = 15 px exactly, so left(x) == right(x - 15) there,
  // except where the ball hides that bit of wall from the right camera (the wall is grey,
  // the ball green).
  int checked = 0;
  for (int y = 0; y < left.rows; y += 7)
    for (int x = 20; x < left.cols; x += 5) {
      cv::Vec3b seen_right = right.at<cv::Vec3b>(y, x - 15);
      if (disp.at<float>(y, x) == 15.0f && seen_right[0] == seen_right[1]) {
        CHECK(left.at<cv::Vec3b>(y, x) == seen_right);
        ++checked;
      }
    }
  CHECK(checked > 1000);
  // The ball's centre pixel carries d = f B / Z of the ball.
  int u = static_cast<int>(std::lround(500 * ball.centre.x / ball.centre.z + 159.5));
  int v = static_cast<int>(std::lround(500 * ball.centre.y / ball.centre.z + 119.5));
  CHECK(disp.at<float>(v, u) == doctest::Approx(500 * 0.06 / ball.centre.z));
}

TEST_CASE("a PFM header that claims more than the file holds is an error, before allocating") {
  fs::path dir = scratch("pfm");
  auto error_of = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    try {
      read_pfm((dir / name).string());
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string p = (dir / "huge.pfm").string();
  CHECK(error_of("huge.pfm", "Pf\n100000 100000\n-1\n" + std::string(16, '\0')) ==
        "'" + p + "' is truncated (PFM data shorter than 100000x100000 floats)");
  CHECK(error_of("wide.pfm", "PF\n2147483647 2147483647\n-1\n").find("is truncated") != std::string::npos);
  CHECK(error_of("nan.pfm", "Pf\n1 1\nnan\n" + std::string(4, '\0')).find("is not a PFM file (bad header)") != std::string::npos);
  CHECK(error_of("overflow.pfm", "Pf\n99999999999 1\n-1\n").find("is not a PFM file (bad header)") != std::string::npos);
  CHECK(error_of("big_endian.pfm", "Pf\n1 1\n1\n" + std::string(4, '\0')).find("big-endian") != std::string::npos);
  CHECK(error_of("ok.pfm", std::string("Pf\n1 1\n-1\n") + std::string("\0\0\x80\x3f", 4)).empty());
}

TEST_CASE("frame patterns: one integer conversion, checked when the graph loads") {
  CHECK(format_frame_path("out/%06d.png", 12) == "out/000012.png");
  CHECK(format_frame_path("out/100%%_%-3i|.png", 7) == "out/100%_7  |.png");
  CHECK(format_frame_path("out/frame.png", 3) == "out/frame_3.png");
  // snprintf took the pattern as its format: %s read the frame number as a pointer.
  CHECK_THROWS_WITH_AS(format_frame_path("out/%s.png", 1),
                       "pattern \"out/%s.png\": % must start an integer conversion such as %06d (width at most 32); write %% for a percent sign",
                       Error);
  CHECK_THROWS_WITH_AS(format_frame_path("%d_%d.png", 1),
                       "pattern \"%d_%d.png\": more than one % conversion; the frame number goes in one", Error);
  CHECK_THROWS_AS(format_frame_path("%999999999d.png", 1), Error);
  CHECK(frame_pattern_problem("data/*%s.png", true).empty());  // a glob is not formatted
  CHECK(frame_pattern_problem("100%%.png", false) ==
        "pattern \"100%%.png\": no % conversion for the frame number (such as %06d)");
  try {
    load_graph_text(one_source_graph("source.images", {{"pattern", "in/%n.png"}}).dump(), "g.json", io_registry());
    FAIL("loaded");
  } catch (const GraphError& e) {
    REQUIRE(e.messages().size() == 1);
    CHECK(e.messages()[0].find("/nodes/0/params/pattern: node 'src' (source.images): pattern \"in/%n.png\": %") !=
          std::string::npos);
  }
}
