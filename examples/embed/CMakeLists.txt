# A program that embeds mxr, built against an installed package:
#   cmake -S examples/embed -B build-embed -DCMAKE_PREFIX_PATH=<mxr prefix>
#   cmake --build build-embed && build-embed/embed <mxr prefix>/share/mxr/graphs/test_pattern.json
cmake_minimum_required(VERSION 3.22)
project(mxr_embed LANGUAGES CXX)

find_package(mxr 0.1 CONFIG REQUIRED)

add_executable(embed embed.cpp)
target_link_libraries(embed PRIVATE mxr::nodes)
