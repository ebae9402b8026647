mxr_add_test(test_marker
  synth.cpp
  reference.cpp
  test_apriltag.cpp
  test_aruco.cpp
  test_draw.cpp
  test_marker_depth.cpp
  test_pose.cpp
LIBS mxr_marker)
