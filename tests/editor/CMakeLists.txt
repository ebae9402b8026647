mxr_add_test(test_format test_format.cpp LIBS mxr_runtime)
target_compile_definitions(test_format PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_format graphrun)
mxr_add_test(test_problems test_problems.cpp LIBS mxr_nodes)
mxr_add_test(test_serve test_serve.cpp LIBS mxr_runtime PkgConfig::HTTPLIB ${OpenCV_LIBS})
target_compile_definitions(test_serve PRIVATE GRAPHRUN="$<TARGET_FILE:graphrun>")
add_dependencies(test_serve graphrun)

# The editor's own code in node, and the editor in Debian's chromium (playwright-core),
# against this build's graphrun. scripts/setup.sh installs node, chromium and web/'s
# packages and builds web/dist.
find_program(MXR_NODE node)
if(MXR_NODE)
  add_test(NAME editor_web COMMAND ${MXR_NODE} --test web/tests/graph.test.js web/tests/roundtrip.test.js
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  add_test(NAME editor_browser COMMAND ${MXR_NODE} --test web/tests/browser.test.js WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(editor_web editor_browser PROPERTIES TIMEOUT 300
    ENVIRONMENT "GRAPHRUN=$<TARGET_FILE:graphrun>;MXR_ARTEFACTS=${CMAKE_BINARY_DIR}/editor")
else()
  message(WARNING "node not found: the editor's tests are not registered (scripts/setup.sh installs it)")
endif()
