mxr_add_test(test_interact test_collision.cpp LIBS mxr_interact)
