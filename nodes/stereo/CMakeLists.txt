add_library(mxr_stereo STATIC
  block_match.cpp
  block_match_avx2.cpp
  calibrate.cpp
  depth.cpp
  matchers.cpp
  rectify.cpp
  register.cpp
  rig_io.cpp
)
# The AVX2 row loop; block_match.cpp calls it only when the CPU has AVX2.
set_source_files_properties(block_match_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mpopcnt")
target_link_libraries(mxr_stereo PUBLIC mxr_types)
