mxr_add_bench(bench_runtime bench_runtime.cpp LIBS mxr_io mxr_util)
# Not a Google Benchmark: a long run of a graph with memory and latency sampled (issue 11 §5).
add_executable(soak soak.cpp)
target_link_libraries(soak PRIVATE mxr_nodes CLI11::CLI11)
