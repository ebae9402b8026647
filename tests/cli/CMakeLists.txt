mxr_add_test(test_cli test_cli.cpp LIBS mxr_runtime)
target_compile_definitions(test_cli PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_cli graphrun)
