mxr_add_test(test_morph test_morph.cpp LIBS mxr_morph)
