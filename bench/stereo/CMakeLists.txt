mxr_add_bench(bench_stereo bench_stereo.cpp bench_sgm.cpp LIBS mxr_stereo)
