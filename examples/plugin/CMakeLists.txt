# An mxr plugin built outside mxr, against an installed package:
#   cmake -S examples/plugin -B build-skin -DCMAKE_PREFIX_PATH=<mxr prefix>
#   cmake --build build-skin && ctest --test-dir build-skin
#   MXR_PLUGIN_PATH=build-skin <mxr prefix>/bin/graphrun run examples/plugin/skin.json
cmake_minimum_required(VERSION 3.22)
project(mxr_skin LANGUAGES CXX)

find_package(mxr 0.1 CONFIG REQUIRED)
find_package(doctest REQUIRED)

# The node, apart from the registration, so that the test can register it itself.
add_library(skin_node STATIC skin.cpp)
set_target_properties(skin_node PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(skin_node PUBLIC mxr::nodes)

# The plugin: libmxr_skin.so, loaded with dlopen (a MODULE, never linked against).
add_library(mxr_skin MODULE plugin.cpp)
target_link_libraries(mxr_skin PRIVATE skin_node)

enable_testing()
add_executable(test_skin test_skin.cpp)
target_link_libraries(test_skin PRIVATE skin_node doctest::doctest)
target_compile_definitions(test_skin PRIVATE MXR_SKIN_PLUGIN="$<TARGET_FILE:mxr_skin>")
add_dependencies(test_skin mxr_skin)
add_test(NAME test_skin COMMAND test_skin)
