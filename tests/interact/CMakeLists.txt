mxr_add_test(test_interact test_collision.cpp test_menu_hit.cpp LIBS mxr_interact)
