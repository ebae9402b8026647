# render/: OpenGL 3.3 core through GLVND's libOpenGL, headless via EGL (Mesa surfaceless,
# llvmpipe), windowed via GLFW; GLM for the GL-side math; tinyobjloader for OBJ meshes.
add_library(mxr_render STATIC
  camera.cpp
  gl_context.cpp
  mesh.cpp
  register.cpp
  render_node.cpp
  renderer.cpp
)
target_link_libraries(mxr_render PUBLIC mxr_types glfw OpenGL::GL OpenGL::EGL glm::glm
                      tinyobjloader::tinyobjloader)
