mxr_add_test(test_problems test_problems.cpp LIBS mxr_nodes)
