// Per-pixel extractors and conditioning at 160x120, 320x240 and 640x480, single thread,
// side by side with the plain OpenCV chain doing the same work. Thesis Table 5.1 (VGA,
// its 2011 test machine) is printed beside each as the `thesis_ms` counter.
//
//   build-extract/bin/bench_extract --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <opencv2/videoio.hpp>

#include "nodes/extract/colour.hpp"
#include "nodes/extract/foreground.hpp"
#include "nodes/mask/mask_ops.hpp"
#include "nodes/morph/morph.hpp"
#include "nodes/extract/shadow.hpp"
#include "nodes/register_all.hpp"
#include "runtime/graph.hpp"
#include "runtime/scheduler.hpp"

namespace {

cv::Size size_of(const benchmark::State& state) {
  return {static_cast<int>(state.range(0)), static_cast<int>(state.range(1))};
}

// A frame that exercises every branch: smooth random colour, plus a foreground square
// and a shadowed band over a background that differs from it.
struct Frames {
  cv::Mat background, image, mask, background_hsv, disparity;
  explicit Frames(cv::Size size) {
    cv::setNumThreads(1);
    background.create(size, CV_8UC3);
    cv::RNG rng(1);
    rng.fill(background, cv::RNG::UNIFORM, 40, 220);
    cv::GaussianBlur(background, background, cv::Size(7, 7), 0);
    image = background.clone();
    const cv::Rect object(size.width / 4, size.height / 4, size.width / 4, size.height / 3);
    image(object).setTo(cv::Scalar(30, 60, 200));
    cv::Mat band = image(cv::Rect(size.width / 2, size.height / 2, size.width / 3, size.height / 4));
    band.convertTo(band, -1, 0.6);
    cv::Mat noise(size, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 12);
    image += noise;
    mask.create(size, CV_8UC1);
    mxr::foreground_bgr(image, background, 25, mxr::ChannelCombine::Any, mask);
    cv::cvtColor(background, background_hsv, cv::COLOR_BGR2HSV);
    disparity.create(size, CV_32FC1);
    rng.fill(disparity, cv::RNG::UNIFORM, 0.f, 64.f);
  }
};

void thesis(benchmark::State& state, double vga_ms) {
  if (state.range(0) == 640) state.counters["thesis_ms"] = vga_ms;
}

#define SIZES ->Args({160, 120})->Args({320, 240})->Args({640, 480})->Unit(benchmark::kMillisecond)

// --- colour extraction: fused pass vs cvtColor + inRange (thesis: HSV 5.64, colour 7.57)
void BM_Colour_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  const mxr::HsvRange range{170, 20, 60, 255, 40, 255};
  cv::Mat mask;
  for (auto _ : state) {
    mxr::colour_extract(f.image, range, mask);
    benchmark::DoNotOptimize(mask.data);
  }
  thesis(state, 7.570);
}
BENCHMARK(BM_Colour_mxr) SIZES;

void BM_Colour_cvtColor_inRange(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat hsv, low, high, mask;
  for (auto _ : state) {
    cv::cvtColor(f.image, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, cv::Scalar(170, 60, 40), cv::Scalar(179, 255, 255), low);
    cv::inRange(hsv, cv::Scalar(0, 60, 40), cv::Scalar(20, 255, 255), high);
    cv::bitwise_or(low, high, mask);
    benchmark::DoNotOptimize(mask.data);
  }
  thesis(state, 7.570);
}
BENCHMARK(BM_Colour_cvtColor_inRange) SIZES;

void BM_Colour_cvtColor_inRange_nowrap(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat hsv, mask;
  for (auto _ : state) {
    cv::cvtColor(f.image, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, cv::Scalar(5, 60, 40), cv::Scalar(20, 255, 255), mask);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Colour_cvtColor_inRange_nowrap) SIZES;

void BM_HsvConversion_cvtColor(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat hsv;
  for (auto _ : state) {
    cv::cvtColor(f.image, hsv, cv::COLOR_BGR2HSV);
    benchmark::DoNotOptimize(hsv.data);
  }
  thesis(state, 5.640);
}
BENCHMARK(BM_HsvConversion_cvtColor) SIZES;

// --- the colour node in a graph against the same function in a loop (issue 13 section 4):
// a source of the VGA frame above -> extract.colour -> sink.null on a pool of 1 or 2
// threads. The source is source.images on the frame as a PNG, looped (decoded once), or
// source.video on an MJPG AVI of it (decoded for every frame, on a thread beside the node's
// when there are two). Each iteration runs rounds of 200 frames of every variant in turn,
// so that a host whose speed wanders over seconds slows them alike. Counters (p50s, ms):
// the node's process time from the graph's stats; colour_extract called in a loop on the
// decoded image, timed the same way (steady_clock around the call, into the scheduler's
// histogram); cvtColor + inRange so timed (the reference); for the video, the loop on
// frames decoded one by one on the calling thread, and on 2 threads the loop beside a
// thread that decodes (nothing shared but the machine).
// args: threads, source (0 images, 1 video)
void BM_Colour_graph_vs_loop(benchmark::State& state) {
  constexpr int kRounds = 10, kFrames = 200;
  const int threads = static_cast<int>(state.range(0));
  const bool video = state.range(1) == 1;
  cv::setNumThreads(1);
  Frames f({640, 480});
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string png = (dir / "mxr_bench_colour.png").string(), avi = (dir / "mxr_bench_colour.avi").string();
  cv::imwrite(png, f.image);
  mxr::json source = {{"id", "src"}, {"type", "source.images"}, {"partition", "pool"},
                      {"params", {{"pattern", png}, {"loop", true}, {"count", kFrames}}}};
  if (video) {
    cv::VideoWriter writer(avi, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30, f.image.size());
    for (int i = 0; i < 100; ++i) writer.write(f.image);
    source = {{"id", "src"}, {"type", "source.video"}, {"partition", "pool"},
              {"params", {{"path", avi}, {"loop", true}, {"count", kFrames}}}};
  }
  const mxr::json doc = {
      {"format", "mxr.graph"}, {"version", 1}, {"partitions", {{"pool", {{"threads", threads}}}}},
      {"nodes", {source,
                 {{"id", "colour"}, {"type", "extract.colour"}, {"partition", "pool"},
                  {"params", {{"h_min", 170}, {"h_max", 20}, {"s_min", 60}, {"v_min", 40}}}},
                 {{"id", "out"}, {"type", "sink.null"}, {"partition", "pool"}}}},
      {"edges", {{{"from", "src.image"}, {"to", "colour.image"}}, {{"from", "colour.mask"}, {"to", "out.in"}}}}};
  const mxr::Graph graph = mxr::load_graph_text(doc.dump(), "bench_colour.json", mxr::builtin_registry());
  const mxr::HsvRange range{170, 20, 60, 255, 40, 255};
  const cv::Mat image = cv::imread(png);
  cv::VideoCapture capture;
  if (video) capture.open(avi);
  mxr::Histogram in_graph, in_loop, reference, decoding, beside;
  cv::Mat mask, hsv, low, high, frame;
  // kFrames calls of `call`, each timed.
  const auto timed = [](mxr::Histogram& h, auto&& call) {
    for (int i = 0; i < kFrames; ++i) {
      const auto start = std::chrono::steady_clock::now();
      call();
      h.add(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count());
    }
  };
  for (auto _ : state)
    for (int round = 0; round < kRounds; ++round) {
      mxr::Scheduler s(graph);
      s.open();
      s.run();
      for (const mxr::NodeStats& n : s.stats().nodes)
        if (n.id == "colour") in_graph.merge(n.process);
      timed(in_loop, [&] { mxr::colour_extract(image, range, mask); });
      timed(reference, [&] {
        cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
        cv::inRange(hsv, cv::Scalar(170, 60, 40), cv::Scalar(179, 255, 255), low);
        cv::inRange(hsv, cv::Scalar(0, 60, 40), cv::Scalar(20, 255, 255), high);
        cv::bitwise_or(low, high, mask);
      });
      if (!video) continue;
      for (int i = 0; i < kFrames; ++i) {
        if (!capture.read(frame)) {
          capture.set(cv::CAP_PROP_POS_FRAMES, 0);
          capture.read(frame);
        }
        const auto start = std::chrono::steady_clock::now();
        mxr::colour_extract(frame, range, mask);
        decoding.add(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count());
      }
      if (threads != 2) continue;
      std::atomic<bool> stop{false};
      std::thread decoder([&] {
        cv::VideoCapture c(avi);
        cv::Mat m;
        while (!stop.load())
          if (!c.read(m)) c.set(cv::CAP_PROP_POS_FRAMES, 0);
      });
      timed(beside, [&] { mxr::colour_extract(image, range, mask); });
      stop = true;
      decoder.join();
    }
  benchmark::DoNotOptimize(mask.data);
  state.counters["graph_p50_ms"] = in_graph.percentile_ms(0.5);
  state.counters["loop_p50_ms"] = in_loop.percentile_ms(0.5);
  state.counters["graph_vs_loop"] = in_graph.percentile_ms(0.5) / in_loop.percentile_ms(0.5);
  state.counters["cvtColor_inRange_p50_ms"] = reference.percentile_ms(0.5);
  state.counters["graph_vs_cvtColor_inRange"] = in_graph.percentile_ms(0.5) / reference.percentile_ms(0.5);
  if (video) state.counters["decoding_loop_p50_ms"] = decoding.percentile_ms(0.5);
  if (video && threads == 2) state.counters["beside_decoder_p50_ms"] = beside.percentile_ms(0.5);
  state.SetLabel(std::string(video ? "source.video (decoding)" : "source.images (decoded once)") + ", threads " +
                 std::to_string(threads));
}
BENCHMARK(BM_Colour_graph_vs_loop)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->Iterations(1);

// --- foreground extraction (thesis: FE1 GS 100.0, FE1 RGB 148.95, FE2 333.3)
void BM_Foreground1_gray_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat gray, bg_gray, mask;
  cv::cvtColor(f.background, bg_gray, cv::COLOR_BGR2GRAY);
  for (auto _ : state) {
    cv::cvtColor(f.image, gray, cv::COLOR_BGR2GRAY);
    mxr::foreground_gray(gray, bg_gray, 30, mask);
    benchmark::DoNotOptimize(mask.data);
  }
  thesis(state, 100.005);
}
BENCHMARK(BM_Foreground1_gray_mxr) SIZES;

void BM_Foreground1_gray_opencv(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat gray, bg_gray, diff, mask;
  cv::cvtColor(f.background, bg_gray, cv::COLOR_BGR2GRAY);
  for (auto _ : state) {
    cv::cvtColor(f.image, gray, cv::COLOR_BGR2GRAY);
    cv::absdiff(gray, bg_gray, diff);
    cv::threshold(diff, mask, 30, 255, cv::THRESH_BINARY);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Foreground1_gray_opencv) SIZES;

void BM_Foreground1_bgr_all_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat mask;
  for (auto _ : state) {
    mxr::foreground_bgr(f.image, f.background, 30, mxr::ChannelCombine::All, mask);
    benchmark::DoNotOptimize(mask.data);
  }
  thesis(state, 148.951);
}
BENCHMARK(BM_Foreground1_bgr_all_mxr) SIZES;

void BM_Foreground1_bgr_any_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat mask;
  for (auto _ : state) {
    mxr::foreground_bgr(f.image, f.background, 30, mxr::ChannelCombine::Any, mask);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Foreground1_bgr_any_mxr) SIZES;

// The same with OpenCV calls: absdiff, per-channel threshold, then min over channels.
void BM_Foreground1_bgr_all_opencv(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat diff, over, ch[3], mask;
  for (auto _ : state) {
    cv::absdiff(f.image, f.background, diff);
    cv::threshold(diff, over, 30, 255, cv::THRESH_BINARY);
    cv::split(over, ch);
    cv::min(ch[0], ch[1], mask);
    cv::min(mask, ch[2], mask);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Foreground1_bgr_all_opencv) SIZES;

void BM_Foreground2_euclidean_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat mask;
  for (auto _ : state) {
    mxr::foreground_euclidean(f.image, f.background, 30, mask);
    benchmark::DoNotOptimize(mask.data);
  }
  thesis(state, 333.334);
}
BENCHMARK(BM_Foreground2_euclidean_mxr) SIZES;

void BM_Foreground2_euclidean_opencv(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat img16, bg16, diff, sq, sum, mask;
  for (auto _ : state) {
    f.image.convertTo(img16, CV_16S);
    f.background.convertTo(bg16, CV_16S);
    cv::subtract(img16, bg16, diff);
    diff.convertTo(diff, CV_32F);
    cv::multiply(diff, diff, sq);
    cv::transform(sq, sum, cv::Matx13f(1, 1, 1));
    cv::compare(sum, 900, mask, cv::CMP_GT);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Foreground2_euclidean_opencv) SIZES;

void BM_Foreground_mog2_opencv(benchmark::State& state) {
  Frames f(size_of(state));
  auto mog2 = cv::createBackgroundSubtractorMOG2(500, 16, false);
  cv::Mat mask;
  for (int i = 0; i < 20; ++i) mog2->apply(f.background, mask);
  for (auto _ : state) {
    mog2->apply(f.image, mask);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_Foreground_mog2_opencv) SIZES;

// --- shadow suppression (thesis 203.2): fused pass vs cvtColor + the OpenCV-call version
void BM_Shadow_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat object, shadow;
  for (auto _ : state) {
    mxr::shadow_suppress_hsv(f.image, f.background_hsv, f.mask, {}, object, shadow);
    benchmark::DoNotOptimize(object.data);
  }
  thesis(state, 203.182);
}
BENCHMARK(BM_Shadow_mxr) SIZES;

void BM_Shadow_opencv(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat hsv, ch[3], bg[3], ratio_lo, ratio_hi, dh, dh2, ds, t1, t2, shadow, object;
  cv::split(f.background_hsv, bg);
  cv::Mat vb_alpha, vb_beta, bg_hue_wrap;
  bg[2].convertTo(vb_alpha, CV_32F, 0.4);
  bg[2].convertTo(vb_beta, CV_32F, 0.9);
  for (auto _ : state) {
    cv::cvtColor(f.image, hsv, cv::COLOR_BGR2HSV);
    cv::split(hsv, ch);
    cv::Mat v;
    ch[2].convertTo(v, CV_32F);
    cv::compare(v, vb_alpha, ratio_lo, cv::CMP_GE);
    cv::compare(v, vb_beta, ratio_hi, cv::CMP_LE);
    cv::absdiff(ch[0], bg[0], dh);
    cv::subtract(cv::Scalar(180), dh, dh2);
    cv::min(dh, dh2, dh);
    cv::compare(dh, 30, t1, cv::CMP_LE);
    cv::subtract(ch[1], bg[1], ds, cv::noArray(), CV_16S);
    cv::compare(ds, 40, t2, cv::CMP_LE);
    cv::bitwise_and(ratio_lo, ratio_hi, shadow);
    cv::bitwise_and(shadow, t1, shadow);
    cv::bitwise_and(shadow, t2, shadow);
    cv::bitwise_and(shadow, f.mask, shadow);
    cv::bitwise_and(f.mask, ~shadow, object);
    benchmark::DoNotOptimize(object.data);
  }
}
BENCHMARK(BM_Shadow_opencv) SIZES;

// --- conditioning (thesis: erode 6.54, dilate 6.52), 3x3 box, one iteration
void BM_Erode_3x3(benchmark::State& state) {
  Frames f(size_of(state));
  const cv::Mat k = mxr::structuring_element(mxr::ElementShape::Rect, 3);
  cv::Mat out;
  for (auto _ : state) {
    mxr::morph(f.mask, mxr::MorphOp::Erode, k, 1, out);
    benchmark::DoNotOptimize(out.data);
  }
  thesis(state, 6.542);
}
BENCHMARK(BM_Erode_3x3) SIZES;

void BM_Dilate_3x3(benchmark::State& state) {
  Frames f(size_of(state));
  const cv::Mat k = mxr::structuring_element(mxr::ElementShape::Rect, 3);
  cv::Mat out;
  for (auto _ : state) {
    mxr::morph(f.mask, mxr::MorphOp::Dilate, k, 1, out);
    benchmark::DoNotOptimize(out.data);
  }
  thesis(state, 6.519);
}
BENCHMARK(BM_Dilate_3x3) SIZES;

void BM_Open_3x3(benchmark::State& state) {
  Frames f(size_of(state));
  const cv::Mat k = mxr::structuring_element(mxr::ElementShape::Rect, 3);
  cv::Mat out;
  for (auto _ : state) {
    mxr::morph(f.mask, mxr::MorphOp::Open, k, 1, out);
    benchmark::DoNotOptimize(out.data);
  }
  thesis(state, 6.542 + 6.519);
}
BENCHMARK(BM_Open_3x3) SIZES;

void BM_Close_3x3(benchmark::State& state) {
  Frames f(size_of(state));
  const cv::Mat k = mxr::structuring_element(mxr::ElementShape::Rect, 3);
  cv::Mat out;
  for (auto _ : state) {
    mxr::morph(f.mask, mxr::MorphOp::Close, k, 1, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_Close_3x3) SIZES;

void BM_Dilate_7x7_ellipse(benchmark::State& state) {
  Frames f(size_of(state));
  const cv::Mat k = mxr::structuring_element(mxr::ElementShape::Ellipse, 7);
  cv::Mat out;
  for (auto _ : state) {
    mxr::morph(f.mask, mxr::MorphOp::Dilate, k, 1, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_Dilate_7x7_ellipse) SIZES;

// --- mask ops
void BM_MaskAnd(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat out;
  const cv::Mat other = ~f.mask;
  for (auto _ : state) {
    cv::bitwise_and(f.mask, other, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_MaskAnd) SIZES;

void BM_MaskOr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat out;
  const cv::Mat other = ~f.mask;
  for (auto _ : state) {
    cv::bitwise_or(f.mask, other, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_MaskOr) SIZES;

void BM_MaskNot(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat out;
  for (auto _ : state) {
    cv::bitwise_not(f.mask, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_MaskNot) SIZES;

void BM_MaskInRange_mxr(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat out;
  for (auto _ : state) {
    mxr::mask_in_range(f.disparity, 20.f, 40.f, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_MaskInRange_mxr) SIZES;

void BM_MaskInRange_opencv(benchmark::State& state) {
  Frames f(size_of(state));
  cv::Mat out;
  for (auto _ : state) {
    cv::inRange(f.disparity, 20.f, 40.f, out);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_MaskInRange_opencv) SIZES;

}  // namespace

BENCHMARK_MAIN();
