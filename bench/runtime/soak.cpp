// Soak: runs a graph (by default the main job, graphs/hand_ar.json) for many frames and,
// once a second, samples the process's resident memory and the capture-to-sink latency of
// that second. At the end it reports the growth of anonymous RSS after the first 1000 frames
// and latency p99 over the last 10 % of frames against the first 10 % (issue 11 section 5),
// and exits 1 when either is over its limit (1 MB; 20 %). Growth that is the output itself
// is named and not counted: the AVI muxer (FFmpeg, through OpenCV) keeps an index entry per
// frame of each sink.video until it closes the file, 16 bytes a frame as measured. The
// samples also hold what malloc has handed out (heap_kb) and keeps free (heap_free_kb), which
// tell a leak or a pool that grew (heap_kb rises) from a heap that fragments (only RssAnon).
//
//   build/bin/soak [--frames 100000] [--graph graphs/hand_ar.json] [--csv soak.csv]
//                  [--set ID.PARAM=VALUE]... [--rss-limit-kb 1024] [--creep-limit 0.2]
//
// Every source with a `count` param loops for ever (count -1) unless a --set names its
// count; --frames caps the run. The graph runs on this thread (its main-thread partition
// needs it); a second thread samples.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <malloc.h>
#include <mutex>
#include <string>
#include <thread>

#include "nodes/opencv_parallel.hpp"
#include "nodes/register_all.hpp"
#include "runtime/heap.hpp"
#include "runtime/pipeline.hpp"

namespace {

// Resident memory, kB: all of it (VmRSS) and its anonymous part (RssAnon: the heap and
// the stacks, where a leak grows). The rest is mostly mapped files, shared libraries'
// code: the kernel's proactive reclaim (DAMON pageout on this VM) evicts their cold pages
// and a later call faults them back, so VmRSS moves by what the process never allocated.
struct Rss {
  long all = -1, anon = -1;
};
Rss rss_kb() {
  std::ifstream status("/proc/self/status");
  Rss r;
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) r.all = std::stol(line.substr(6));
    if (line.rfind("RssAnon:", 0) == 0) r.anon = std::stol(line.substr(8));
  }
  return r;
}

// The C heap, kB: what is allocated (small blocks plus mmapped ones) and what malloc keeps
// free. When RssAnon grows and `allocated` does not, the allocator is retaining, not mxr.
struct Heap {
  long allocated = 0, kept_free = 0;
};
Heap heap_kb() {
  const struct mallinfo2 mi = mallinfo2();
  return {static_cast<long>((mi.uordblks + mi.hblkhd) / 1024), static_cast<long>(mi.fordblks / 1024)};
}

bool sets_param(const std::vector<std::string>& sets, const std::string& key) {
  return std::any_of(sets.begin(), sets.end(), [&](const std::string& s) { return s.rfind(key + "=", 0) == 0; });
}

// What the sampler saw, read by main() once the run is over.
struct Samples {
  long rss_at_1000 = -1, rss_max_after_1000 = 0;
  long heap_at_1000 = 0, heap_max_after_1000 = 0;
  std::int64_t frames_at_1000 = 0;
  mxr::Histogram first_tenth, before_last_tenth;
  bool have_first = false, have_last = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"soak: a graph for many frames, memory and latency sampled every second"};
  std::string graph = "graphs/hand_ar.json", csv = "soak.csv";
  std::int64_t frames = 100000;
  long rss_limit_kb = 1024;
  double creep_limit = 0.2;
  std::vector<std::string> sets;
  app.add_option("--graph", graph, "graph file");
  app.add_option("--frames", frames, "frames to run")->check(CLI::Range(std::int64_t{1000}, std::int64_t{1} << 40));
  app.add_option("--csv", csv, "per-second samples: seconds, frames, rss_kb, anon_kb, heap_kb, heap_free_kb, p50_ms, p99_ms");
  app.add_option("--set", sets, "override a param: ID.PARAM=VALUE");
  app.add_option("--rss-limit-kb", rss_limit_kb, "most growth of anonymous RSS after the first 1000 frames");
  app.add_option("--creep-limit", creep_limit, "most relative rise of p99 latency, last 10 % vs first 10 %");
  CLI11_PARSE(app, argc, argv);
  mxr::tune_heap_for_long_runs();  // as graphrun does
  mxr::use_partition_parallel_for();

  const mxr::Registry& registry = mxr::builtin_registry();
  mxr::RunOptions options;
  options.max_frames = frames;
  int video_sinks = 0;
  mxr::Pipeline p = [&] {
    try {
      mxr::Graph g = mxr::load_graph_file(graph, registry, sets);
      for (const mxr::NodeInstance& n : g.nodes) {
        video_sinks += n.type->spec.type == "sink.video";
        const bool has_count = std::any_of(n.type->spec.params.begin(), n.type->spec.params.end(),
                                           [](const mxr::ParamSpec& s) { return s.name == "count"; });
        if (n.type->spec.is_source() && has_count && !sets_param(sets, n.id + ".count"))
          sets.push_back(n.id + ".count=-1");
      }
      return mxr::Pipeline::load(graph, registry, sets, options);
    } catch (const mxr::GraphError& e) {
      for (const auto& m : e.messages()) std::cerr << m << '\n';
      std::exit(2);
    }
  }();
  std::ofstream out(csv);
  if (!out) {
    std::cerr << csv << ": cannot write\n";
    return 2;
  }
  out << "seconds,frames,rss_kb,anon_kb,heap_kb,heap_free_kb,p50_ms,p99_ms\n";

  Samples samples;
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  std::thread sampler([&] {
    const auto t0 = std::chrono::steady_clock::now();
    mxr::Histogram previous;
    std::unique_lock lock(m);
    while (!cv.wait_for(lock, std::chrono::seconds(1), [&] { return done; })) {
      const mxr::RunStats s = p.stats();
      const Rss rss = rss_kb();
      const Heap heap = heap_kb();
      mxr::Histogram second = s.latency;
      second.subtract(previous);
      previous = s.latency;
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      out << t << ',' << s.frames << ',' << rss.all << ',' << rss.anon << ',' << heap.allocated << ',' << heap.kept_free
          << ',' << second.percentile_ms(0.5) << ','
          << second.percentile_ms(0.99) << '\n'
          << std::flush;
      if (s.frames >= 1000 && samples.rss_at_1000 < 0) {
        samples.rss_at_1000 = rss.anon, samples.heap_at_1000 = heap.allocated;
        samples.frames_at_1000 = s.frames;
      }
      if (samples.rss_at_1000 >= 0) {
        samples.rss_max_after_1000 = std::max(samples.rss_max_after_1000, rss.anon);
        samples.heap_max_after_1000 = std::max(samples.heap_max_after_1000, heap.allocated);
      }
      if (!samples.have_first && s.frames >= frames / 10) {
        samples.first_tenth = s.latency;
        samples.have_first = true;
      }
      if (!samples.have_last && s.frames >= frames - frames / 10) {
        samples.before_last_tenth = s.latency;
        samples.have_last = true;
      }
    }
  });
  int rc = 0;
  try {
    const mxr::HeapTrimmer trimmer;  // as graphrun does
    p.run();
  } catch (const std::exception& e) {
    std::cerr << graph << ": " << e.what() << '\n';
    rc = 1;
  }
  {
    std::lock_guard lock(m);
    done = true;
  }
  cv.notify_one();
  sampler.join();
  if (rc) return rc;

  const mxr::RunStats s = p.stats();
  std::printf("%lld frames in %.1f s (%.1f fps); samples in %s\n", static_cast<long long>(s.frames), s.wall_s,
              s.frames / s.wall_s, csv.c_str());
  // Samples come once a second, so the windows below hold whole seconds of frames.
  if (samples.rss_at_1000 < 0 || !samples.have_last) {
    std::printf("soak: too short to judge: no sample after frame 1000 or inside the last 10 %%\n");
    return 1;
  }
  mxr::Histogram last_tenth = s.latency;
  last_tenth.subtract(samples.before_last_tenth);
  const long total_growth = samples.rss_max_after_1000 - samples.rss_at_1000;
  const long avi_index_kb = static_cast<long>(16 * video_sinks * (s.frames - samples.frames_at_1000) / 1024);
  const long growth = total_growth - avi_index_kb;
  const double first_p99 = samples.first_tenth.percentile_ms(0.99), last_p99 = last_tenth.percentile_ms(0.99);
  const double creep = first_p99 > 0 ? last_p99 / first_p99 - 1 : 0;
  std::printf("anonymous RSS after 1000 frames %ld kB, highest after that %ld kB: growth %ld kB, of which %ld kB the AVI "
              "index of %d sink.video (16 B a frame): %ld kB besides (limit %ld)\n",
              samples.rss_at_1000, samples.rss_max_after_1000, total_growth, avi_index_kb, video_sinks, growth,
              rss_limit_kb);
  std::printf("malloc's allocated blocks after 1000 frames %ld kB, highest after that %ld kB: %+ld kB\n",
              samples.heap_at_1000, samples.heap_max_after_1000, samples.heap_max_after_1000 - samples.heap_at_1000);
  std::printf("latency p99: first %lld frames %.3f ms, last %lld frames %.3f ms: %+.1f %% (limit %+.0f %%)\n",
              static_cast<long long>(samples.first_tenth.count()), first_p99,
              static_cast<long long>(last_tenth.count()), last_p99, 100 * creep, 100 * creep_limit);
  return growth <= rss_limit_kb && creep <= creep_limit ? 0 : 1;
}
