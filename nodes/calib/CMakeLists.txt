add_library(mxr_calib STATIC
  marker_depth.cpp
  register.cpp
)
target_link_libraries(mxr_calib PUBLIC mxr_types)
