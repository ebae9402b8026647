# The shipped graphs render with Mesa, which leaks per GL context (tests/render/mesa_leak.cpp).
# test_hand_ar also checks bench_hand_ar's reference loop, so it builds that loop too.
mxr_add_test(test_graphs test_graphs.cpp test_hand_ar.cpp test_floating_ui.cpp test_degenerate_images.cpp
             ../render/mesa_leak.cpp
             ${CMAKE_SOURCE_DIR}/bench/io/hand_ar_loop.cpp LIBS mxr_nodes)
