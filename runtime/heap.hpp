// The C heap of a process that runs a graph for hours.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace mxr {

// Sets glibc malloc for a long run. By default malloc maps a block of more than 128 KiB on
// its own, until the first such block is freed: from then on blocks up to that size come
// from the heap (the "dynamic mmap threshold"). A 1 MiB block that Mesa's llvmpipe takes in
// a draw call and frees every ~1500 frames of hand_ar then found no free run in a heap
// fragmented by the libraries' per-frame temporaries (300-600 KiB), and each time the heap
// grew by 1028 KiB for good: 4 MB in 24000 frames (issue 11, section 5).
// Mapping blocks of 1 MiB and more, always, ends that; the heap returns its free top to the
// system only beyond 8 MiB, since below that the per-frame temporaries would be trimmed and
// faulted back in every frame. A no-op where malloc is not glibc's. Executables call it
// first thing (graphrun, soak); a library leaves the host process's malloc alone.
void tune_heap_for_long_runs();

// While it lives, hands the heap's free pages back to the system every `period`
// (malloc_trim). The per-frame temporaries of OpenCV's findContours (309 KB at VGA),
// FFmpeg's encoder (461 KB) and AprilTag's threshold image (614 KB) leave free holes
// between longer-lived blocks that malloc keeps resident, and they are not mxr's to pool:
// in hand_ar at 60 fps anonymous RSS rose 4 MB over the first 20000 frames, 0.5 MB with a
// trim every 5 s. A trim takes up to ~4 ms, holding one arena's lock at a time, and the
// pages it gave back are faulted in again by the next frames: once every few seconds that
// is noise. A no-op where malloc is not glibc's. graphrun and soak hold one while a graph
// runs; like tune_heap_for_long_runs, it is the executable's choice, not the library's.
class HeapTrimmer {
 public:
  explicit HeapTrimmer(std::chrono::milliseconds period = std::chrono::seconds(5));
  ~HeapTrimmer();
  HeapTrimmer(const HeapTrimmer&) = delete;
  HeapTrimmer& operator=(const HeapTrimmer&) = delete;

  // Trims done so far.
  int trims() const;

 private:
  mutable std::mutex m_;
  std::condition_variable wake_;
  bool stop_ = false;  // under m_
  int trims_ = 0;      // under m_
  std::thread thread_;
};

}  // namespace mxr
