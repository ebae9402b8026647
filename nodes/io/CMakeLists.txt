add_library(mxr_io STATIC
  image_files.cpp
  push.cpp
  register.cpp
  sinks.cpp
  sources.cpp
  synthetic_stereo.cpp
  test_pattern.cpp
  v4l2.cpp
  v4l2_format.cpp
)
target_link_libraries(mxr_io PUBLIC mxr_types)
