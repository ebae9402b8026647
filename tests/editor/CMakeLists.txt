mxr_add_test(test_format test_format.cpp LIBS mxr_runtime)
target_compile_definitions(test_format PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_format graphrun)
mxr_add_test(test_problems test_problems.cpp LIBS mxr_nodes)
