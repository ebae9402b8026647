mxr_add_bench(bench_render bench_render.cpp LIBS mxr_render)
