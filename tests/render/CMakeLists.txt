# Headless: the render tests make their own EGL context on Mesa's surfaceless platform
# (llvmpipe), so ctest needs no display, no Xvfb and no GPU. The windowed cases (GLFW)
# skip without a DISPLAY; the extra test below runs them under a private Xvfb where the
# package xvfb is installed.
mxr_add_test(test_render test_camera.cpp test_scene.cpp test_render_node.cpp test_window.cpp
             mesa_leak.cpp
             LIBS mxr_render)
find_program(XVFB Xvfb)
if(XVFB)
  add_test(NAME render_window_under_xvfb
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/with_xvfb.sh $<TARGET_FILE:test_render> --test-case=window:*
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(render_window_under_xvfb PROPERTIES TIMEOUT 120)
endif()
