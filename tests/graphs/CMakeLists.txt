# The shipped graphs render with Mesa, which leaks per GL context (tests/render/mesa_leak.cpp).
mxr_add_test(test_graphs test_graphs.cpp test_hand_ar.cpp test_floating_ui.cpp ../render/mesa_leak.cpp LIBS mxr_nodes)
