// The C heap of a process that runs a graph for hours.
#pragma once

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

}  // namespace mxr
