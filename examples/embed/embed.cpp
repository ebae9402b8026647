// mxr in another program: load a graph file, tap one of its outputs, run the graph on its
// own thread and read the tapped packets on this one (runtime/pipeline.hpp). Built against
// an installed mxr (the README's "Install and use from another project").
//   embed GRAPH      e.g. <prefix>/share/mxr/graphs/test_pattern.json
#include <iostream>
#include <opencv2/core.hpp>

#include "nodes/register_all.hpp"
#include "runtime/pipeline.hpp"

int main(int argc, char** argv) try {
  if (argc != 2) return std::cerr << "usage: embed GRAPH\n", 2;
  // --set style overrides; every problem in the file is one GraphError, with file:line:col.
  mxr::Pipeline pipeline = mxr::Pipeline::load(argv[1], mxr::builtin_registry(),
                                               {"src.count=30", "video.path=embed.avi"});
  // Lossless: the source waits for this reader, as it would behind a full `block` edge.
  auto frames = pipeline.tap("src.image", {.capacity = 4, .policy = mxr::QueuePolicy::Block});
  pipeline.start();  // opens every node and runs the graph on a thread of its own
  int count = 0;
  double brightness = 0;
  for (const mxr::Packet& packet : *frames) {  // until the stream ends
    const cv::Mat& image = packet.get<cv::Mat>();
    brightness += cv::mean(image)[0];
    ++count;
  }
  pipeline.wait();  // throws mxr::Error if a node failed
  std::cout << pipeline.stats().table() << count << " frames read from src.image, mean blue "
            << brightness / count << '\n';
} catch (const mxr::Error& e) {
  std::cerr << e.what() << '\n';
  return 1;
}
