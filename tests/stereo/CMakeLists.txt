mxr_add_test(test_stereo test_block_match.cpp LIBS mxr_stereo)
