# Headless: the render tests make their own EGL context on Mesa's surfaceless platform
# (llvmpipe), so ctest needs no display, no Xvfb and no GPU.
mxr_add_test(test_render test_camera.cpp test_scene.cpp test_render_node.cpp LIBS mxr_render)
