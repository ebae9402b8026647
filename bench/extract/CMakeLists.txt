mxr_add_bench(bench_extract bench_extract.cpp LIBS mxr_extract mxr_mask mxr_morph)
