// graphs/hand_ar.json as a hand-written sequential loop: the reference issue 12 section 7
// measures the graph against. One thread calls, frame after frame, the same algorithm
// functions that hand_ar's nodes call in their process(), in the graph's order:
//
//   SyntheticArRenderer -> grey -> BlockMatcher ----------------------------.
//                      \-> grey -> AprilTagDetector, poses, pose refinement  |
//                      \-> foreground_bgr -> shadow_suppress_hsv --.         |
//                      \-> colour_extract ------------------- AND -> open -> find_blobs
//   -> bounding_spheres -> collision_events -> Renderer (EGL) -> VideoWriter, JSON lines
//
// Every setting comes from the loaded graph (its nodes' validated params, hand.json's
// nodes spliced in as hand/...), through the functions the nodes' open() uses, and the
// outputs go where the graph's sinks would write them. tests/graphs checks that the loop's
// spheres and events equal the graph's, so the two compute the same thing.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "runtime/graph.hpp"

namespace mxr::bench {

class HandArLoop {
 public:
  // `graph`: hand_ar.json, loaded. With `render` false the render and the video are left
  // out (the vision nodes and the JSON-lines logs only). Does what the nodes' open() does
  // (the GL context, the matcher, the source's static scene); throws mxr::Error naming the
  // node when the graph is not the one the loop was written for.
  HandArLoop(const Graph& graph, bool render);
  ~HandArLoop();
  HandArLoop(const HandArLoop&) = delete;
  HandArLoop& operator=(const HandArLoop&) = delete;

  // Runs the source's `count` frames, writing the logs (and the video); returns the count.
  std::int64_t run();

 private:
  struct State;
  std::unique_ptr<State> s_;
};

// "" when two JSON-lines logs hold the same values at the same seqs, else the first
// difference: "line 43: A has {"seq":42,...}, B has {"seq":42,...}".
std::string compare_logs(const std::string& a, const std::string& b);

}  // namespace mxr::bench
