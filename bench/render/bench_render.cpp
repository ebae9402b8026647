// render.scene's three stages for one 640x480 frame and 10 objects on markers, mono and
// side_by_side, headless (EGL surfaceless: llvmpipe on this machine, the GL_RENDERER is
// printed in the context). Each stage ends with glFinish so its time is its own.
//
//   BM_Upload    video frame(s) -> persistent texture (glTexSubImage2D)
//   BM_Draw      background + 10 lit objects, every eye
//   BM_ReadBack  framebuffer -> cv::Mat (glReadPixels)
//   BM_Frame     all three, as the node runs them; process_cpu_ms counts every thread's
//                CPU (llvmpipe rasterises on its own threads), which is what a user's
//                CPU meter shows. Anaglyph still draws its video as a full-screen triangle
//                (a blit ignores the colour mask), the other modes blit it.
// References in the same run:
//   BM_CopyFrame     cv::Mat::copyTo of the same bytes: the floor for upload / read-back
//   BM_CpuComposite  the thesis's CPU route (5.6.2: "rendered to the marker position
//                    using the CPU before integrating it with the image ... cannot be
//                    performed in real-time"): copy the video, cv::projectPoints the 10
//                    cubes, cv::fillConvexPoly their faces (no lighting, no depth test)
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "render/gl_context.hpp"
#include "render/renderer.hpp"
#include "runtime/stats.hpp"

using namespace mxr::render;

namespace {

const cv::Size kEye{640, 480};
const mxr::CameraModel kK = mxr::pinhole_camera(525, 525, 319.5, 239.5, {640, 480});

mxr::Markers ten_markers() {
  mxr::Markers markers;
  for (int i = 0; i < 10; ++i) {
    mxr::Marker m;
    m.id = i;
    m.has_pose = true;
    cv::Mat R;
    cv::Rodrigues(cv::Vec3d(0.3 + 0.05 * i, -0.2, 0.1 * i), R);
    m.rotation = cv::Matx33d(R);
    m.translation = {-0.2 + 0.045 * i, (i % 2 ? 0.06 : -0.06), 0.6 + 0.02 * i};
    markers.push_back(m);
  }
  return markers;
}

std::shared_ptr<const mxr::Scene> ten_objects() {
  const mxr::SceneShape shapes[] = {mxr::SceneShape::Cube, mxr::SceneShape::Sphere, mxr::SceneShape::Arrow,
                                    mxr::SceneShape::Axes, mxr::SceneShape::Plane};
  auto scene = std::make_shared<mxr::Scene>();
  for (int i = 0; i < 10; ++i) {
    mxr::SceneObject o;
    o.name = "object" + std::to_string(i);
    o.shape = shapes[i % 5];
    o.marker = i;
    o.offset = {0, 0, -0.025};
    o.half = {0.025, 0.025, 0.025};
    o.radius = 0.025;
    o.length = 0.05;
    o.colour = {0.2f + 0.08f * static_cast<float>(i), 0.5f, 0.8f};
    scene->objects.push_back(o);
  }
  return scene;
}

struct Fixture {
  std::unique_ptr<GlContext> context = GlContext::headless();
  std::map<StereoMode, std::unique_ptr<Renderer>> renderers;
  cv::Mat left{kEye, CV_8UC3}, right{kEye, CV_8UC3}, out;
  mxr::Markers markers = ten_markers();
  mxr::SceneState scene = mxr::initial_state(ten_objects());

  Fixture() {
    mxr::place_objects(markers, scene);
    cv::randu(left, 0, 256);
    cv::randu(right, 0, 256);
  }
  Renderer& renderer(StereoMode mode) {
    auto& r = renderers[mode];
    if (!r) r = std::make_unique<Renderer>(RenderOptions{kEye, mode}, scene.scene);
    return *r;
  }
  FrameState frame(StereoMode mode) const {
    FrameState f;
    f.eyes = mode == StereoMode::Mono ? std::array<EyeCamera, 2>{EyeCamera{kK}, EyeCamera{kK}}
                                      : off_axis_eyes(kK, 0.065, 0.7);
    f.video = {0, mode == StereoMode::Mono ? 0 : 1};
    f.scene = &scene;
    return f;
  }
  void upload(Renderer& r, StereoMode mode) {
    r.upload(0, left);
    if (mode != StereoMode::Mono) r.upload(1, right);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

StereoMode mode_of(const benchmark::State& state) { return static_cast<StereoMode>(state.range(0)); }

void label(benchmark::State& state) {
  state.SetLabel(std::string(stereo_mode_names()[state.range(0)]) + ", " + fixture().context->renderer());
}

void BM_Upload(benchmark::State& state) {
  Fixture& f = fixture();
  const StereoMode mode = mode_of(state);
  Renderer& r = f.renderer(mode);
  for (auto _ : state) {
    f.upload(r, mode);
    r.finish();
  }
  label(state);
}

void BM_Draw(benchmark::State& state) {
  Fixture& f = fixture();
  const StereoMode mode = mode_of(state);
  Renderer& r = f.renderer(mode);
  f.upload(r, mode);
  const FrameState frame = f.frame(mode);
  for (auto _ : state) {
    r.draw(frame);
    r.finish();
  }
  label(state);
}

void BM_ReadBack(benchmark::State& state) {
  Fixture& f = fixture();
  const StereoMode mode = mode_of(state);
  Renderer& r = f.renderer(mode);
  f.upload(r, mode);
  r.draw(f.frame(mode));
  r.finish();
  for (auto _ : state) {
    r.read_back(f.out);
    benchmark::DoNotOptimize(f.out.data);
  }
  label(state);
}

void BM_Frame(benchmark::State& state) {
  Fixture& f = fixture();
  const StereoMode mode = mode_of(state);
  Renderer& r = f.renderer(mode);
  const FrameState frame = f.frame(mode);
  const double cpu_started = mxr::process_cpu_s();
  for (auto _ : state) {
    f.upload(r, mode);
    r.draw(frame);
    r.read_back(f.out);
    benchmark::DoNotOptimize(f.out.data);
  }
  state.counters["process_cpu_ms"] =
      benchmark::Counter(1e3 * (mxr::process_cpu_s() - cpu_started), benchmark::Counter::kAvgIterations);
  label(state);
  // Thesis 5.6.1: two 640x480 frames through Direct3D ran at under 10 fps (> 100 ms).
  if (mode != StereoMode::Mono) state.counters["thesis_stereo_ms"] = 100;
}

void BM_CopyFrame(benchmark::State& state) {
  Fixture& f = fixture();
  const int eyes = static_cast<int>(state.range(0)) == 0 ? 1 : 2;
  cv::Mat dst(kEye, CV_8UC3);
  for (auto _ : state) {
    for (int e = 0; e < eyes; ++e) f.left.copyTo(dst);
    benchmark::DoNotOptimize(dst.data);
  }
  state.SetLabel(eyes == 1 ? "one 640x480 frame" : "two 640x480 frames");
}

void BM_CpuComposite(benchmark::State& state) {
  Fixture& f = fixture();
  const cv::Matx33d K = kK.K;
  std::vector<cv::Point3d> cube;
  for (int i = 0; i < 8; ++i)
    cube.emplace_back((i & 1 ? 0.025 : -0.025), (i & 2 ? 0.025 : -0.025), (i & 4 ? 0.0 : -0.05));
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
  cv::Mat out(kEye, CV_8UC3);
  std::vector<cv::Point2d> px;
  std::array<cv::Point, 4> poly;
  for (auto _ : state) {
    f.left.copyTo(out);
    for (const auto& m : f.markers) {
      cv::Vec3d rvec;
      cv::Rodrigues(m.rotation, rvec);
      cv::projectPoints(cube, rvec, m.translation, K, cv::noArray(), px);
      for (const auto& face : faces) {
        for (int k = 0; k < 4; ++k) poly[k] = cv::Point(px[face[k]]);
        cv::fillConvexPoly(out, poly.data(), 4, cv::Scalar(200, 120, 40), cv::LINE_AA);
      }
    }
    benchmark::DoNotOptimize(out.data);
  }
  state.SetLabel("mono, 10 cubes, OpenCV on the CPU");
}

}  // namespace

// Args: 0 = mono, 1 = side_by_side, 3 = anaglyph (StereoMode order).
BENCHMARK(BM_Upload)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Draw)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadBack)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame)->Arg(0)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CopyFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CpuComposite)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
