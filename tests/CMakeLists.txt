# doctest executables, one per area, each test case registered with ctest (run from the
# repo root so tests can find ../shared/data; they skip, saying so, where it is absent).
add_library(mxr_test_main STATIC support/doctest_main.cpp)
target_link_libraries(mxr_test_main PUBLIC doctest::doctest)
target_include_directories(mxr_test_main PUBLIC ${CMAKE_SOURCE_DIR})

include(${doctest_DIR}/doctest.cmake)
# mxr_add_test(NAME SOURCES... LIBS lib...)
function(mxr_add_test name)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE mxr_test_main ${T_LIBS})
  doctest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} ADD_LABELS 1
                         PROPERTIES TIMEOUT 300)
endfunction()

# The node areas and the parts that are not nodes.
mxr_add_folders(runtime ${MXR_AREAS} render graphs cli editor)
