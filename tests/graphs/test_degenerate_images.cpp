// Every node type that takes images, fed the images a crop, a resize or a Python node can
// hand it by mistake: empty, one pixel, one row, one column, a few pixels, in four pixel
// types. Each firing must end in outputs or an error (mxr's, or OpenCV's, which the
// scheduler reports with the node and seq), never a crash. libapriltag 3.3 crashed on an
// image of fewer than 3 rows left to search; this is where a library like it shows.
#include <doctest/doctest.h>

#include <opencv2/core.hpp>
#include <string>
#include <typeindex>
#include <vector>

#include "nodes/register_all.hpp"
#include "runtime/node_runner.hpp"

TEST_CASE("every node that takes images survives empty, 1-pixel, 1-row and 1-column images" *
          doctest::timeout(300)) {
  const mxr::Registry& registry = mxr::builtin_registry();
  const std::vector<cv::Size> sizes{{0, 0},   {1, 1},   {2, 2},   {3, 3},  {640, 1},
                                    {1, 480}, {640, 2}, {2, 480}, {7, 5},  {17, 3}};
  const int types[] = {CV_8UC1, CV_8UC3, CV_32FC1, CV_16SC1};
  int exercised = 0, firings = 0, errors = 0;
  for (const mxr::NodeType* type : registry.all()) {
    const mxr::NodeSpec& spec = type->spec;
    if (spec.is_source()) continue;
    bool images_only = true;
    for (const auto& in : spec.inputs)
      if (in.required && in.cpp_type != std::type_index(typeid(cv::Mat))) images_only = false;
    if (!images_only) continue;
    bool opened = false;
    for (const cv::Size size : sizes)
      for (const int pixel : types) {
        CAPTURE(spec.type);
        CAPTURE(size);
        CAPTURE(pixel);
        cv::Mat image;
        if (size.area() > 0) image = cv::Mat(size, pixel, cv::Scalar::all(100));
        try {
          mxr::NodeRunner node(registry, spec.type);
          opened = true;
          for (const auto& in : spec.inputs)
            if (in.cpp_type == std::type_index(typeid(cv::Mat)))
              node.push(in.name, mxr::Packet::make<cv::Mat>(image, 0, 0));
          ++firings;
          node.run();
          node.close();
        } catch (const std::exception& e) {
          ++errors;
          CHECK(std::string(e.what()).size() > 0);
        }
      }
    if (opened) ++exercised;
  }
  MESSAGE(exercised, " node types, ", firings, " firings, ", errors, " of them errors");
  // Not vacuous: the image nodes (extract, mask, morph, body, marker, stereo, render) ran.
  CHECK(exercised >= 20);
  CHECK(firings > errors);
}
