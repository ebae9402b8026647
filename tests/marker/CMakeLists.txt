# Synthetic marker views, shared with tests/calib.
add_library(mxr_marker_synth STATIC synth.cpp)
target_link_libraries(mxr_marker_synth PUBLIC mxr_marker)
target_include_directories(mxr_marker_synth PUBLIC ${CMAKE_SOURCE_DIR})

mxr_add_test(test_marker
  reference.cpp
  test_apriltag.cpp
  test_aruco.cpp
  test_aruco_search.cpp
  test_draw.cpp
  test_pose.cpp
  test_refine_track.cpp
  test_smooth.cpp
LIBS mxr_marker mxr_marker_synth)
