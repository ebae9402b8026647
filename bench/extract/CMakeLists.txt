mxr_add_bench(bench_extract bench_extract.cpp LIBS mxr_nodes)
