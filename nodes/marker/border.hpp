// Whether a detected marker lies wholly inside the image. A marker cut by the image border
// can decode to a wrong id and its quad snaps to the border: its corners are not trusted.
#pragma once

#include <array>
#include <opencv2/core.hpp>

namespace mxr::marker {

// True when the marker's black square (`corners`, marker order) grown by `ring` of its
// edge on every side (the white border the detector needs, as a fraction of the black
// square's edge) lies at least `margin` px inside an image of `size` (OpenCV pixels: the
// image spans -0.5 .. cols - 0.5).
bool marker_inside_image(const std::array<cv::Point2f, 4>& corners, cv::Size size, double ring,
                         double margin = 1.0);

}  // namespace mxr::marker
