add_library(mxr_marker STATIC
  apriltag_detector.cpp
  apriltag_node.cpp
  aruco_detector.cpp
  aruco_node.cpp
  aruco_search.cpp
  border.cpp
  draw.cpp
  image_input.cpp
  pose.cpp
  pose_refine.cpp
  pose_params.cpp
  register.cpp
  smooth.cpp
)
# Debian splits libapriltag's common/ helpers (image_u8_destroy, ...) into
# libapriltag-utils, which apriltag.pc does not list.
find_library(APRILTAG_UTILS_LIB apriltag-utils REQUIRED)
target_link_libraries(mxr_marker PUBLIC mxr_types PkgConfig::APRILTAG ${APRILTAG_UTILS_LIB})
# ArucoSearch matches detectMarkers to the bit only if its float sums round as OpenCV's
# baseline build rounds them: no fused multiply-adds, whatever -march a user builds with.
set_source_files_properties(aruco_search.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
