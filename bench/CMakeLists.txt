# Google Benchmark executables in build/bin/: bench_<area>. Each measures mxr side by side
# with its reference (OpenCV's function, the plain loop) in one run.
# mxr_add_bench(NAME SOURCES... LIBS lib...)
function(mxr_add_bench name)
  cmake_parse_arguments(B "" "" "LIBS" ${ARGN})
  add_executable(${name} ${B_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE benchmark::benchmark ${B_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
endfunction()

mxr_add_folders(runtime ${MXR_AREAS} render)
