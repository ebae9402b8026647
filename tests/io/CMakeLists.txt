mxr_add_test(test_io test_io.cpp LIBS mxr_io mxr_util)
