mxr_add_bench(bench_marker bench_marker.cpp ${CMAKE_SOURCE_DIR}/tests/marker/synth.cpp LIBS mxr_marker)
