mxr_add_bench(bench_stereo bench_stereo.cpp LIBS mxr_stereo)
