add_library(mxr_marker STATIC
  register.cpp
)
target_link_libraries(mxr_marker PUBLIC mxr_types PkgConfig::APRILTAG)
