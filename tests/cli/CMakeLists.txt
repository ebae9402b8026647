mxr_add_test(test_cli test_cli.cpp LIBS mxr_runtime)
target_compile_definitions(test_cli PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_cli graphrun)

# scripts/check_setup_deps.py on fake build trees and set-up scripts.
add_test(NAME check_setup_deps COMMAND tests/cli/check_setup_deps_test.sh WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(check_setup_deps PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
