// OpenCV's parallel loops (cv::parallel_for_, inside cvtColor, remap, the ArUco search, ...)
// within the caller's partition: a partition of one thread runs them on that thread, as
// its `threads` says; a wider partition or any other thread, on OpenCV's TBB arena as
// before. Left alone, OpenCV adds a thread per core beside every partition: the thesis's
// one vision thread became two, and at camera rate TBB's spinning costs more CPU than the
// second thread saves time (marker.aruco on OpenCV's tutorial photo: 6.6 ms of CPU a frame
// on 2 threads, 4.5 ms on one, for 1 ms less latency).
//
// This replaces OpenCV's parallel_for backend (cv::parallel::setParallelForBackend, which
// OpenCV offers against such over-subscription), for the whole process: call it once, early,
// before other threads use OpenCV (graphrun's main, the Python module's import).
#pragma once

namespace mxr {

void use_partition_parallel_for();

}  // namespace mxr
