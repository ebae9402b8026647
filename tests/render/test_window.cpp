// Windowed mode (GLFW). Needs an X display: without DISPLAY these cases skip, saying so;
// ctest runs them under a private Xvfb (with_xvfb.sh, tests/render/CMakeLists.txt),
// where Mesa's llvmpipe renders behind GLX.
#include <doctest/doctest.h>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdlib>
#include <opencv2/core.hpp>

#include "render/gl.hpp"
#include "render/gl_context.hpp"
#include "render/renderer.hpp"

using namespace mxr::render;

namespace {

bool have_display() {
  if (std::getenv("DISPLAY") != nullptr) return true;
  MESSAGE("no DISPLAY: windowed rendering not tested here (ctest runs it under Xvfb)");
  return false;
}

// The window's back buffer as BGR, top row first.
cv::Mat window_pixels(cv::Size size) {
  cv::Mat m(size, CV_8UC3), flipped;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, size.width, size.height, GL_BGR, GL_UNSIGNED_BYTE, m.data);
  cv::flip(m, flipped, 0);
  return flipped;
}

}  // namespace

TEST_CASE("window: resizing keeps the picture's aspect ratio (letterboxed, not stretched)") {
  if (!have_display()) return;
  const cv::Size eye(320, 240);
  auto context = GlContext::window(eye, "mxr test", false);
  Renderer renderer(RenderOptions{eye, StereoMode::Mono}, std::make_shared<const mxr::Scene>());
  // Top half one colour, bottom half another: the blit to the window must not flip it.
  cv::Mat video(eye, CV_8UC3, cv::Scalar(40, 160, 220));
  video.rowRange(eye.height / 2, eye.height).setTo(cv::Scalar(200, 30, 90));
  renderer.upload(0, video);
  FrameState frame;
  frame.eyes[0].camera = mxr::pinhole_camera(300, 300, 159.5, 119.5, eye);
  frame.video = {0, 0};

  GLFWwindow* window = glfwGetCurrentContext();
  REQUIRE(window != nullptr);
  glfwSetWindowSize(window, 600, 240);  // twice as wide as the picture's ratio allows
  for (int i = 0; i < 250 && context->framebuffer_size() != cv::Size(600, 240); ++i) {
    glfwWaitEventsTimeout(0.02);
  }
  REQUIRE(context->framebuffer_size() == cv::Size(600, 240));
  renderer.draw(frame);
  // Mesa takes up a resized drawable at a later swap (one or more frames, as the X server
  // answers): show frames until the window's right-hand part exists.
  const cv::Vec3b top(40, 160, 220), bottom(200, 30, 90), black(0, 0, 0);
  cv::Mat shown;
  for (int i = 0; i < 20; ++i) {
    renderer.blit_to_window(context->framebuffer_size());
    shown = window_pixels(context->framebuffer_size());
    if (shown.at<cv::Vec3b>(180, 458) == bottom) break;
    context->swap_and_poll();
  }
  // 320x240 in 600x240: a 320-wide picture centred, black bars of 140 px each side.
  const cv::Rect picture = letterbox(eye, {600, 240});
  CHECK(picture == cv::Rect(140, 0, 320, 240));
  CHECK(shown.at<cv::Vec3b>(60, 300) == top);
  CHECK(shown.at<cv::Vec3b>(180, 300) == bottom);
  CHECK(shown.at<cv::Vec3b>(60, 141) == top);
  CHECK(shown.at<cv::Vec3b>(180, 458) == bottom);
  CHECK(shown.at<cv::Vec3b>(60, 10) == black);
  CHECK(shown.at<cv::Vec3b>(60, 138) == black);
  CHECK(shown.at<cv::Vec3b>(180, 461) == black);
  CHECK(shown.at<cv::Vec3b>(180, 590) == black);
  // The read-back frame is the picture itself, whatever the window's size.
  cv::Mat out;
  renderer.read_back(out);
  CHECK(cv::norm(out, video, cv::NORM_INF) == 0);
}

TEST_CASE("window: quad_buffer on a display without stereo is an error naming modes that work") {
  if (!have_display()) return;
  CHECK_THROWS_WITH_AS(GlContext::window({320, 240}, "mxr test", true),
                       doctest::Contains("use side_by_side, top_bottom or anaglyph"), mxr::Error);
}
