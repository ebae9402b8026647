add_library(mxr_io STATIC
  image_files.cpp
  push.cpp
  register.cpp
  sinks.cpp
  sources.cpp
  synthetic_ar.cpp
  synthetic_stereo.cpp
  test_pattern.cpp
  v4l2.cpp
  v4l2_format.cpp
)
# source.synthetic_ar draws its tag from libapriltag's family codes (mxr_marker).
target_link_libraries(mxr_io PUBLIC mxr_types mxr_marker)
