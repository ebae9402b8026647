cmake_minimum_required(VERSION 3.22)
project(mxr VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The area libraries are linked into the shared libmxr_nodes.so, so all code is PIC. mxr's
# own functions are never interposed, so calls inside a library stay direct and inlinable.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)

option(MXR_BUILD_TESTS "Build the tests" ON)
option(MXR_BUILD_BENCH "Build the benchmarks" ON)
option(MXR_FUZZ "Build the libFuzzer harnesses (clang; scripts/fuzz.sh)" OFF)
set(MXR_SANITIZE "" CACHE STRING "Sanitizers: address,undefined or thread")
# Not in sanitizer builds by default: /usr/bin/python3 loads an instrumented module only
# with the sanitizer's runtime preloaded (LD_PRELOAD=libasan.so).
if(MXR_SANITIZE)
  option(MXR_BUILD_PYTHON "Build the Python module (python/)" OFF)
else()
  option(MXR_BUILD_PYTHON "Build the Python module (python/)" ON)
endif()

add_compile_options(-Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-fno-semantic-interposition)
endif()
# GCC 12 warns about std::string's own memcpy on "literal" + std::string at -O2
# (GCC bug 105329, a false positive inside libstdc++).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
if(MXR_SANITIZE)
  add_compile_options(-fsanitize=${MXR_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${MXR_SANITIZE})
endif()

find_package(Threads REQUIRED)
# The OpenCV modules the nodes' public headers and libmxr_nodes use (cmake/mxrConfig.cmake.in
# finds the same for a user of the installed package).
set(MXR_OPENCV_COMPONENTS core imgproc imgcodecs videoio video calib3d features2d aruco)
find_package(OpenCV 4 REQUIRED COMPONENTS ${MXR_OPENCV_COMPONENTS})
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(glfw3 REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glm QUIET)
find_package(tinyobjloader REQUIRED)
# OpenCV's own TBB backend, behind nodes/opencv_parallel.cpp.
find_package(TBB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# runtime/: packets, ports, specs, params, loader, scheduler. No OpenCV algorithms, no GL.
# Shared, as is mxr_nodes: graphrun and the plugins it loads must share one runtime (one
# registry, one set of port types and inline statics), not each carry a copy.
add_library(mxr_runtime SHARED
  runtime/graph.cpp
  runtime/graph_format.cpp
  runtime/heap.cpp
  runtime/json_pos.cpp
  runtime/log.cpp
  runtime/node.cpp
  runtime/node_runner.cpp
  runtime/params.cpp
  runtime/pipeline.cpp
  runtime/plugin.cpp
  runtime/port_types.cpp
  runtime/registry.cpp
  runtime/schema.cpp
  runtime/scheduler.cpp
  runtime/stats.cpp
  runtime/tap.cpp
)
target_include_directories(mxr_runtime PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
target_compile_features(mxr_runtime PUBLIC cxx_std_20)
target_link_libraries(mxr_runtime PUBLIC nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads PRIVATE ${CMAKE_DL_LIBS})

# nodes/: one folder per area; each adds its sources to mxr_nodes.
# The value types shared by nodes and the renderer (nodes/types.hpp).
add_library(mxr_types STATIC nodes/band_pool.cpp nodes/camera_model.cpp nodes/opencv_parallel.cpp nodes/scene.cpp
            nodes/storage.cpp nodes/types.cpp)
target_link_libraries(mxr_types PUBLIC mxr_runtime ${OpenCV_LIBS} PRIVATE TBB::tbb)
# TBB's templates, instantiated there, synchronise inside libtbb, which TSan does not see:
# left uninstrumented, as they were inside libopencv_core before, telling TSan what the
# loops order (the loops' bodies stay instrumented where they are compiled).
if(MXR_SANITIZE MATCHES "thread")
  set_source_files_properties(nodes/opencv_parallel.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=thread
                              COMPILE_DEFINITIONS MXR_TSAN_ANNOTATE=1)
endif()

# nodes/<area>/: one static library per area (mxr_io, mxr_stereo, ...), so an area's
# tests and benchmarks build without the others; an area is the prefix of its node types
# (io holds source.* and sink.*). This list is the only one: tests/, bench/ and register_all()
# (through the generated nodes/areas.inc) follow it.
set(MXR_AREAS io util extract mask morph body stereo marker calib interact eval)
set(MXR_AREAS_INC "")
foreach(area ${MXR_AREAS})
  add_subdirectory(nodes/${area})
  string(APPEND MXR_AREAS_INC "MXR_AREA(${area})\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/generated/nodes/areas.inc CONTENT "${MXR_AREAS_INC}")
# render/: GLFW + OpenGL render node(s) (mxr_render).
add_subdirectory(render)

add_library(mxr_nodes SHARED nodes/register_all.cpp)
# Whole archives: the installed headers promise every algorithm, not only what the
# registration list happens to reach. (Given as link options, before the objects: CMake's
# WHOLE_ARCHIVE feature refuses mxr_types, which the areas also link plainly.)
set(nodes_archives mxr_types mxr_render)
list(TRANSFORM MXR_AREAS PREPEND mxr_ OUTPUT_VARIABLE area_libs)
list(APPEND nodes_archives ${area_libs})
list(TRANSFORM nodes_archives REPLACE "(.+)" "$<TARGET_FILE:\\1>" OUTPUT_VARIABLE archive_files)
target_include_directories(mxr_nodes PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_link_options(mxr_nodes PRIVATE LINKER:--whole-archive ${archive_files} LINKER:--no-whole-archive)
target_link_libraries(mxr_nodes PUBLIC mxr_runtime ${OpenCV_LIBS} PRIVATE ${nodes_archives})

add_executable(graphrun tools/graphrun/main.cpp tools/graphrun/serve.cpp tools/graphrun/serve_preview.cpp)
target_link_libraries(graphrun PRIVATE mxr_nodes CLI11::CLI11 PkgConfig::HTTPLIB)
# `graphrun serve` serves the editor that scripts/setup.sh builds into web/dist.
target_compile_definitions(graphrun PRIVATE MXR_WEB_DIR="${CMAKE_SOURCE_DIR}/web/dist")

include(cmake/install.cmake)

# add_subdirectory for each folder named that has a CMakeLists.txt; a folder that has one
# but is not named stops the configure instead of being silently left unbuilt.
function(mxr_add_folders)
  file(GLOB files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
  foreach(file ${files})
    get_filename_component(folder ${file} DIRECTORY)
    if(NOT folder IN_LIST ARGN)
      file(RELATIVE_PATH here ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
      message(FATAL_ERROR "${here}/${folder} is in no list: add it to MXR_AREAS (CMakeLists.txt) "
                          "if it tests or benches an area of nodes/, else to ${here}/CMakeLists.txt")
    endif()
  endforeach()
  foreach(folder ${ARGN})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/CMakeLists.txt)
      add_subdirectory(${folder})
    endif()
  endforeach()
endfunction()

if(MXR_BUILD_TESTS)
  find_package(doctest REQUIRED)
  include(CTest)
  add_subdirectory(tests)
endif()
if(MXR_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(MXR_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
# fuzz/: libFuzzer harnesses (MXR_FUZZ) and their regression replays (tests).
if(MXR_BUILD_TESTS OR MXR_FUZZ)
  add_subdirectory(fuzz)
endif()
