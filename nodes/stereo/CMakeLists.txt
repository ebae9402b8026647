add_library(mxr_stereo STATIC
  register.cpp
)
target_link_libraries(mxr_stereo PUBLIC mxr_types)
