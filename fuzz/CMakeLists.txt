# Fuzz harnesses (issue 11): fuzz/NAME.cpp is one LLVMFuzzerTestOneInput per parser.
#   Normal build: fuzz_replay_NAME feeds it fuzz/regressions/NAME (every input that once
#   crashed it or broke its property) and the seeds in the tree; ctest runs it as fuzz.NAME.
#   MXR_FUZZ=ON (clang 14, scripts/fuzz.sh): fuzz_NAME, a libFuzzer binary, and
#   fuzz_inputs, which writes the dictionary and generated seeds.
set(MXR_FUZZ_HARNESSES graph set params rig pfm png obj)
set(mxr_fuzz_libs_graph mxr_nodes)
set(mxr_fuzz_libs_set mxr_nodes)
set(mxr_fuzz_libs_params mxr_nodes)
set(mxr_fuzz_libs_rig mxr_stereo)
set(mxr_fuzz_libs_pfm mxr_io)
set(mxr_fuzz_libs_png mxr_io)
set(mxr_fuzz_libs_obj mxr_render)
# Inputs in the tree that each replay takes besides its regression corpus.
set(mxr_fuzz_seeds_graph ${CMAKE_SOURCE_DIR}/graphs)

add_library(mxr_fuzz_support STATIC fuzz.cpp)
target_include_directories(mxr_fuzz_support PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(mxr_fuzz_support PRIVATE MXR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

if(MXR_BUILD_TESTS)
  foreach(h ${MXR_FUZZ_HARNESSES})
    add_executable(fuzz_replay_${h} ${h}.cpp replay.cpp)
    target_link_libraries(fuzz_replay_${h} PRIVATE mxr_fuzz_support ${mxr_fuzz_libs_${h}})
    add_test(NAME fuzz.${h}
             COMMAND fuzz_replay_${h} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${h} ${mxr_fuzz_seeds_${h}}
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
    set_tests_properties(fuzz.${h} PROPERTIES LABELS fuzz TIMEOUT 120)
  endforeach()
endif()

if(MXR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MXR_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # Coverage feedback only where the harnesses' parsers live; the other node code is
  # linked for its specs (and still built with the sanitizers of MXR_SANITIZE).
  set(coverage -fsanitize=fuzzer-no-link)
  target_compile_options(mxr_runtime PRIVATE ${coverage})
  target_compile_options(mxr_fuzz_support PRIVATE ${coverage})
  foreach(f nodes/storage.cpp nodes/io/image_files.cpp nodes/stereo/rig_io.cpp nodes/camera_model.cpp
            nodes/marker/pose_params.cpp nodes/scene.cpp render/mesh.cpp)
    get_filename_component(dir ${CMAKE_SOURCE_DIR}/${f} DIRECTORY)
    if(f MATCHES "^nodes/(storage|camera_model|scene)\\.cpp$")
      set(dir ${CMAKE_SOURCE_DIR})  # mxr_types is declared at the top
    endif()
    set_property(SOURCE ${CMAKE_SOURCE_DIR}/${f} DIRECTORY ${dir} APPEND PROPERTY COMPILE_OPTIONS ${coverage})
  endforeach()
  add_custom_target(fuzzers)
  foreach(h ${MXR_FUZZ_HARNESSES})
    add_executable(fuzz_${h} ${h}.cpp)
    target_link_libraries(fuzz_${h} PRIVATE mxr_fuzz_support ${mxr_fuzz_libs_${h}})
    target_compile_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${h})
  endforeach()
  add_executable(fuzz_inputs make_inputs.cpp)
  target_link_libraries(fuzz_inputs PRIVATE mxr_nodes)
  add_dependencies(fuzzers fuzz_inputs)
endif()
