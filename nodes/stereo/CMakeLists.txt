add_library(mxr_stereo STATIC
  block_match.cpp
  block_match_avx2.cpp
  block_match_avx512.cpp
  calibrate.cpp
  depth.cpp
  matchers.cpp
  pair.cpp
  rectify.cpp
  register.cpp
  rig_io.cpp
  sgm.cpp
  speckle.cpp
)
# The AVX2 and AVX-512 row loops; block_match.cpp calls each only when the CPU has it.
set_source_files_properties(block_match_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mpopcnt")
set_source_files_properties(block_match_avx512.cpp PROPERTIES COMPILE_OPTIONS
                            "-mavx2;-mpopcnt;-mavx512f;-mavx512bw;-mavx512vl")
target_link_libraries(mxr_stereo PUBLIC mxr_types)
