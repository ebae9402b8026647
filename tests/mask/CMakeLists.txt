mxr_add_test(test_mask test_mask_ops.cpp LIBS mxr_mask)
