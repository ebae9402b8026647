mxr_add_bench(bench_runtime bench_runtime.cpp LIBS mxr_io mxr_util)
