// The OpenGL 3.3 core context the renderer draws with, made current on the calling
// thread (the main thread: the render node runs in a main_thread partition).
//
// Headless (tests, CI, recording): an EGL context on Mesa's surfaceless platform, so no
// display server, window or GPU is needed (llvmpipe renders on the CPU); on other EGL
// drivers it falls back to the default display with EGL_KHR_surfaceless_context. GLFW 3.3
// cannot make surfaceless EGL contexts, hence EGL directly. Windowed: a GLFW window.
// Either way the renderer draws into its own framebuffer object; a window only shows it.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

struct GLFWwindow;

namespace mxr::render {

class GlContext {
 public:
  static std::unique_ptr<GlContext> headless();
  // A resizable window of `size`. `stereo` asks for a quad-buffered context (GLFW_STEREO)
  // and throws mxr::Error when the driver offers none.
  static std::unique_ptr<GlContext> window(cv::Size size, const std::string& title, bool stereo);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  bool has_window() const { return window_ != nullptr; }
  cv::Size framebuffer_size() const;  // the window's, in pixels
  void swap_and_poll();
  bool close_requested() const;  // the window was closed or Esc pressed
  std::string renderer() const;  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"

 private:
  GlContext() = default;
  void* egl_display_ = nullptr;
  void* egl_context_ = nullptr;
  GLFWwindow* window_ = nullptr;
};

}  // namespace mxr::render
