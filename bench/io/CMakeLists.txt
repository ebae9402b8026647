mxr_add_bench(bench_io bench_io.cpp LIBS mxr_io)
