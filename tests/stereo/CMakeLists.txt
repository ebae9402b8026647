mxr_add_test(test_stereo
  test_block_match.cpp
  test_disparity_metrics.cpp
  test_stereo_nodes.cpp
  test_sgm.cpp
  test_speckle.cpp
  LIBS mxr_stereo mxr_eval)
mxr_add_test(test_stereo_pair test_pair.cpp LIBS mxr_nodes)
