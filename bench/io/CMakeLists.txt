mxr_add_bench(bench_io bench_io.cpp LIBS mxr_io)
mxr_add_bench(bench_hand_ar bench_hand_ar.cpp hand_ar_loop.cpp LIBS mxr_nodes)
