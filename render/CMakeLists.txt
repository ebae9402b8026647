add_library(mxr_render STATIC
  register.cpp
)
target_link_libraries(mxr_render PUBLIC mxr_types glfw OpenGL::GL OpenGL::EGL)
