mxr_add_bench(bench_body bench_body.cpp LIBS mxr_body)
