mxr_add_test(test_io test_io.cpp test_synthetic_ar.cpp test_types_json.cpp LIBS mxr_io mxr_util)
mxr_add_test(test_v4l2 test_v4l2.cpp LIBS mxr_nodes)
target_compile_definitions(test_v4l2 PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_v4l2 graphrun)
