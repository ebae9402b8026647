mxr_add_test(test_graphs test_graphs.cpp LIBS mxr_nodes)
