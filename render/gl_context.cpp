#include "render/gl_context.hpp"

#define EGL_NO_X11 1  // keep Xlib's macros (None, Status, ...) out of this file
#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdio>
#include <cstdlib>

#include "render/gl.hpp"
#include "runtime/error.hpp"

namespace mxr::render {

namespace {

std::string egl_error(const char* what) {
  char code[16];
  std::snprintf(code, sizeof code, "0x%04X", static_cast<unsigned>(eglGetError()));
  return std::string("headless OpenGL: ") + what + " failed (EGL error " + code + ")";
}

EGLDisplay surfaceless_display() {
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display != nullptr) {
    EGLDisplay d = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (d != EGL_NO_DISPLAY && eglInitialize(d, nullptr, nullptr)) return d;
  }
  EGLDisplay d = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (d != EGL_NO_DISPLAY && eglInitialize(d, nullptr, nullptr)) return d;
  return EGL_NO_DISPLAY;
}

// Mesa's software rasteriser (llvmpipe: machines without a GPU, CI) hands each frame's
// tiles to a thread per core. A render node is one of its graph's tasks, whose other
// partitions use those cores; the hand-over costs more CPU than it saves (ar_basic_aruco:
// 0.945x the process CPU, median of 10 pairs of runs). So it rasterises on the thread
// that draws, unless the user set LP_NUM_THREADS. Set before the driver loads, which
// reads it once; a GPU's driver ignores it.
void rasterise_on_calling_thread() { setenv("LP_NUM_THREADS", "0", /*overwrite=*/0); }

// GLFW and an EGL display are process-wide: end them with their last context.
int glfw_users = 0;
int egl_users = 0;

}  // namespace

std::unique_ptr<GlContext> GlContext::headless() {
  rasterise_on_calling_thread();
  EGLDisplay display = surfaceless_display();
  if (display == EGL_NO_DISPLAY) throw Error(egl_error("eglInitialize (surfaceless or default display)"));
  std::unique_ptr<GlContext> ctx(new GlContext());
  ctx->egl_display_ = display;
  ++egl_users;

  const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(display, config_attribs, &config, 1, &configs);
  if (!eglBindAPI(EGL_OPENGL_API)) throw Error(egl_error("eglBindAPI(EGL_OPENGL_API)"));
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3,
                                    EGL_CONTEXT_MINOR_VERSION, 3,
                                    EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                    EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                    EGL_NONE};
  // No config is fine where EGL_KHR_no_config_context is offered (surfaceless Mesa).
  EGLContext context = eglCreateContext(display, configs > 0 ? config : EGL_NO_CONFIG_KHR,
                                        EGL_NO_CONTEXT, context_attribs);
  if (context == EGL_NO_CONTEXT) throw Error(egl_error("eglCreateContext (OpenGL 3.3 core)"));
  ctx->egl_context_ = context;
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
    throw Error(egl_error("eglMakeCurrent without a surface (EGL_KHR_surfaceless_context)"));
  return ctx;
}

std::unique_ptr<GlContext> GlContext::window(cv::Size size, const std::string& title, bool stereo) {
  rasterise_on_calling_thread();
  if (glfw_users == 0 && !glfwInit()) {
    const char* why = nullptr;
    glfwGetError(&why);
    throw Error(std::string("window: GLFW cannot start (") + (why ? why : "no reason given") +
                "); is DISPLAY set? Use window=false for headless rendering");
  }
  ++glfw_users;
  std::unique_ptr<GlContext> ctx(new GlContext());
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_STEREO, stereo ? GLFW_TRUE : GLFW_FALSE);
  ctx->window_ = glfwCreateWindow(size.width, size.height, title.c_str(), nullptr, nullptr);
  if (ctx->window_ == nullptr) {
    const char* why = nullptr;
    glfwGetError(&why);
    const std::string reason = why ? why : "no reason given";
    if (--glfw_users == 0) glfwTerminate();
    if (stereo)
      throw Error("stereo 'quad_buffer': this display offers no quad-buffered (stereo) OpenGL "
                  "context (" + reason + "); use side_by_side, top_bottom or anaglyph");
    throw Error("window: cannot create an OpenGL 3.3 core window (" + reason + ")");
  }
  glfwMakeContextCurrent(ctx->window_);
  glfwSwapInterval(1);  // display rate, as the thesis's main thread ran
  return ctx;
}

GlContext::~GlContext() {
  if (window_ != nullptr) {
    glfwDestroyWindow(window_);
    if (--glfw_users == 0) glfwTerminate();
  }
  if (egl_display_ != nullptr) {
    eglMakeCurrent(egl_display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (egl_context_ != nullptr) eglDestroyContext(egl_display_, egl_context_);
    if (--egl_users == 0) eglTerminate(egl_display_);
  }
}

cv::Size GlContext::framebuffer_size() const {
  int w = 0, h = 0;
  if (window_ != nullptr) glfwGetFramebufferSize(window_, &w, &h);
  return {w, h};
}

void GlContext::swap_and_poll() {
  if (window_ == nullptr) return;
  glfwSwapBuffers(window_);
  glfwPollEvents();
}

bool GlContext::close_requested() const {
  return window_ != nullptr &&
         (glfwWindowShouldClose(window_) || glfwGetKey(window_, GLFW_KEY_ESCAPE) == GLFW_PRESS);
}

std::string GlContext::renderer() const {
  const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return s ? s : "";
}

}  // namespace mxr::render
