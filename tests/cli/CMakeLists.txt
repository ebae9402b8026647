mxr_add_test(test_cli test_cli.cpp LIBS mxr_runtime)
target_compile_definitions(test_cli PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_cli graphrun)

# Plugins for test_plugins: one that works (built twice, for the clash between two) and one
# for each way a plugin can fail to load. In their own folder, away from graphrun.
set(test_plugins square:square square_twin:square builtin_clash:builtin_clash bad_spec:bad_spec
                 old_abi:old_abi no_entry:no_entry unresolved:unresolved)
foreach(p ${test_plugins})
  string(REPLACE ":" ";" p ${p})
  list(GET p 0 name)
  list(GET p 1 source)
  add_library(mxr_test_${name} MODULE plugins/${source}.cpp)
  target_link_libraries(mxr_test_${name} PRIVATE mxr_runtime)
  set_target_properties(mxr_test_${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/plugins)
  list(APPEND test_plugin_targets mxr_test_${name})
endforeach()
mxr_add_test(test_plugins test_plugins.cpp LIBS mxr_runtime)
target_compile_definitions(test_plugins PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>"
                           PLUGIN_DIR="${CMAKE_BINARY_DIR}/tests/plugins")
add_dependencies(test_plugins graphrun ${test_plugin_targets})

# scripts/check_setup_deps.py on fake build trees and set-up scripts.
add_test(NAME check_setup_deps COMMAND tests/cli/check_setup_deps_test.sh WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(check_setup_deps PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
