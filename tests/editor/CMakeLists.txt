mxr_add_test(test_format test_format.cpp LIBS mxr_runtime)
target_compile_definitions(test_format PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_format graphrun)
mxr_add_test(test_problems test_problems.cpp LIBS mxr_nodes)
mxr_add_test(test_serve test_serve.cpp LIBS mxr_runtime PkgConfig::HTTPLIB)
target_compile_definitions(test_serve PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_serve graphrun)

