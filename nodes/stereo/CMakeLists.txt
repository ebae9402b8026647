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
  sgm_avx2.cpp
  sgm_avx512.cpp
  speckle.cpp
)
# The AVX2 and AVX-512 row loops; block_match.cpp and sgm.cpp call each only when the CPU
# has it.
set_source_files_properties(block_match_avx2.cpp sgm_avx2.cpp PROPERTIES COMPILE_OPTIONS
                            "-mavx2;-mpopcnt")
set_source_files_properties(block_match_avx512.cpp PROPERTIES COMPILE_OPTIONS
                            "-mavx2;-mpopcnt;-mavx512f;-mavx512bw;-mavx512vl")
set_source_files_properties(sgm_avx512.cpp PROPERTIES COMPILE_OPTIONS
                            "-mavx2;-mpopcnt;-mavx512f;-mavx512bw;-mavx512vl;-mavx512bitalg")
target_link_libraries(mxr_stereo PUBLIC mxr_types)
