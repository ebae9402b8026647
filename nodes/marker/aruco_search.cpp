#include "nodes/marker/aruco_search.hpp"

#include <algorithm>
#include <cstdlib>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include "runtime/error.hpp"

namespace mxr::marker {

void BoxSums::compute(const cv::Mat& gray, int max_window) {
  pad = max_window / 2;
  cv::copyMakeBorder(gray, padded, pad, pad, pad, pad, cv::BORDER_REPLICATE);
  cv::integral(padded, sums, CV_32S);
}

void mean_threshold_inv(const cv::Mat& gray, const BoxSums& sums, int window, double constant,
                        cv::Mat& out) {
  CV_Assert(gray.type() == CV_8UC1 && window % 2 == 1 && window / 2 <= sums.pad);
  // 255 where round(sum / n) >= p + delta, that is 2 sum >= (2 (p + delta) - 1) n: an odd n
  // never puts sum / n on a half, so no rounding tie can tip it. Both sides are integers
  // below 2^24, exact in float, which the SIMD lanes compare.
  const int r = window / 2, n = window * window, offset = 2 * cvFloor(constant) - 1;
  CV_Assert((2.0 * 255 + std::abs(offset)) * n < double(1 << 24));
  out.create(gray.size(), CV_8UC1);
  const cv::v_float32x4 v_n = cv::v_setall_f32(static_cast<float>(n));
  const cv::v_float32x4 v_offset = cv::v_setall_f32(static_cast<float>(offset));
  for (int y = 0; y < gray.rows; ++y) {
    // The window of pixel x spans padded columns x + pad - r .. x + pad + r.
    const int* top = sums.sums.ptr<int>(y + sums.pad - r) + sums.pad - r;
    const int* bottom = sums.sums.ptr<int>(y + sums.pad + r + 1) + sums.pad - r;
    const uchar* p = gray.ptr(y);
    uchar* d = out.ptr(y);
    int x = 0;
    for (; x + 16 <= gray.cols; x += 16) {
      cv::v_uint16x8 p16[2];
      cv::v_expand(cv::v_load(p + x), p16[0], p16[1]);
      cv::v_uint32x4 p32[4];
      cv::v_expand(p16[0], p32[0], p32[1]);
      cv::v_expand(p16[1], p32[2], p32[3]);
      cv::v_int32x4 mask[4];
      for (int q = 0; q < 4; ++q) {
        const int i = x + 4 * q;
        const cv::v_int32x4 sum = cv::v_load(bottom + i + window) - cv::v_load(top + i + window) -
                                  cv::v_load(bottom + i) + cv::v_load(top + i);
        const cv::v_int32x4 pixel = cv::v_reinterpret_as_s32(p32[q]);
        mask[q] = cv::v_reinterpret_as_s32(cv::v_cvt_f32(sum + sum) >=
                                           (cv::v_cvt_f32(pixel + pixel) + v_offset) * v_n);
      }
      // All-ones lanes pack to 0xff: 255.
      cv::v_store(reinterpret_cast<schar*>(d + x),
                  cv::v_pack(cv::v_pack(mask[0], mask[1]), cv::v_pack(mask[2], mask[3])));
    }
    for (; x < gray.cols; ++x) {
      const auto sum = static_cast<int>(static_cast<unsigned>(bottom[x + window]) -
                                        static_cast<unsigned>(top[x + window]) -
                                        static_cast<unsigned>(bottom[x]) + static_cast<unsigned>(top[x]));
      d[x] = 2 * sum >= (2 * p[x] + offset) * n ? 255 : 0;
    }
  }
}

ArucoSearch::ArucoSearch(cv::Ptr<cv::aruco::Dictionary> dictionary,
                         cv::Ptr<cv::aruco::DetectorParameters> params)
    : dictionary_(std::move(dictionary)), params_(std::move(params)) {
  const auto& p = *params_;
  if (p.detectInvertedMarker || p.useAruco3Detection ||
      (p.cornerRefinementMethod != cv::aruco::CORNER_REFINE_NONE &&
       p.cornerRefinementMethod != cv::aruco::CORNER_REFINE_SUBPIX))
    throw Error("ArucoSearch follows detectMarkers only for black markers, without Aruco3, "
                "with no corner refinement or subpix");
  CV_Assert(p.adaptiveThreshWinSizeMin >= 3 && p.adaptiveThreshWinSizeStep > 0 &&
            p.adaptiveThreshWinSizeMax >= p.adaptiveThreshWinSizeMin);
  for (int w = p.adaptiveThreshWinSizeMin; w <= p.adaptiveThreshWinSizeMax;
       w += p.adaptiveThreshWinSizeStep)
    windows_.push_back(w | 1);  // detectMarkers makes an even window odd by adding one
  scales_.resize(windows_.size());
}

void ArucoSearch::detect(const cv::Mat& gray, std::vector<std::vector<cv::Point2f>>& corners,
                         std::vector<int>& ids) {
  CV_Assert(gray.type() == CV_8UC1 && !gray.empty());
  sums_.compute(gray, windows_.back());
  cv::parallel_for_(cv::Range(0, static_cast<int>(scales_.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      mean_threshold_inv(gray, sums_, windows_[i], params_->adaptiveThreshConstant,
                         scales_[i].binary);
      find_squares(scales_[i]);
    }
  });

  std::vector<std::vector<cv::Point2f>> squares;
  std::vector<int> perimeters;
  for (auto& scale : scales_) {
    for (auto& square : scale.squares) {
      // Clockwise in the image, as detectMarkers orders them.
      const double dx1 = square[1].x - square[0].x, dy1 = square[1].y - square[0].y;
      const double dx2 = square[2].x - square[0].x, dy2 = square[2].y - square[0].y;
      if (dx1 * dy2 - dy1 * dx2 < 0.0) std::swap(square[1], square[3]);
      squares.push_back(std::move(square));
    }
    perimeters.insert(perimeters.end(), scale.perimeters.begin(), scale.perimeters.end());
  }
  const std::vector<int> kept = keep_apart(squares, perimeters);

  std::vector<int> found(kept.size(), -1), rotations(kept.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(kept.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i)
      found[i] = identify(gray, squares[kept[i]], rotations[i]);
  });
  corners.clear();
  ids.clear();
  for (std::size_t i = 0; i < kept.size(); ++i) {
    if (found[i] < 0) continue;
    auto& square = squares[kept[i]];
    std::rotate(square.begin(), square.begin() + 4 - rotations[i], square.end());
    corners.push_back(std::move(square));
    ids.push_back(found[i]);
  }

  if (params_->cornerRefinementMethod == cv::aruco::CORNER_REFINE_SUBPIX) {
    const cv::Size window(params_->cornerRefinementWinSize, params_->cornerRefinementWinSize);
    const cv::TermCriteria stop(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS,
                                params_->cornerRefinementMaxIterations,
                                params_->cornerRefinementMinAccuracy);
    cv::parallel_for_(cv::Range(0, static_cast<int>(corners.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i)
        cv::cornerSubPix(gray, corners[i], window, cv::Size(-1, -1), stop);
    });
  }
}

// The contours of one thresholded image that are convex quadrilaterals of a marker's size,
// with sides not too short and corners off the image border.
void ArucoSearch::find_squares(Scale& scale) const {
  const auto& p = *params_;
  const cv::Mat& binary = scale.binary;
  const int side = std::max(binary.cols, binary.rows);
  const auto min_perimeter = static_cast<unsigned>(p.minMarkerPerimeterRate * side);
  const auto max_perimeter = static_cast<unsigned>(p.maxMarkerPerimeterRate * side);
  const int border = p.minDistanceToBorder;
  scale.squares.clear();
  scale.perimeters.clear();
  cv::findContours(binary, scale.contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  std::vector<cv::Point> quad;
  for (const auto& contour : scale.contours) {
    if (contour.size() < min_perimeter || contour.size() > max_perimeter) continue;
    cv::approxPolyDP(contour, quad, double(contour.size()) * p.polygonalApproxAccuracyRate, true);
    if (quad.size() != 4 || !cv::isContourConvex(quad)) continue;
    double shortest_sq = double(side * side);
    for (int j = 0; j < 4; ++j) {
      const cv::Point d = quad[j] - quad[(j + 1) % 4];
      shortest_sq = std::min(shortest_sq, double(d.x) * double(d.x) + double(d.y) * double(d.y));
    }
    const double min_side = double(contour.size()) * p.minCornerDistanceRate;
    if (shortest_sq < min_side * min_side) continue;
    const bool near_border = std::any_of(quad.begin(), quad.end(), [&](const cv::Point& c) {
      return c.x < border || c.y < border || c.x > binary.cols - 1 - border ||
             c.y > binary.rows - 1 - border;
    });
    if (near_border) continue;
    scale.squares.push_back({cv::Point2f(quad[0]), cv::Point2f(quad[1]), cv::Point2f(quad[2]),
                             cv::Point2f(quad[3])});
    scale.perimeters.push_back(static_cast<int>(contour.size()));
  }
}

// The same marker's edge is found at several thresholds and as both sides of its black
// border. Squares whose corners lie within minMarkerDistanceRate of the shorter perimeter
// (mean square distance, over the four ways to pair their corners) are grouped, and each
// group keeps its largest square. detectMarkers' grouping, pairs visited in its order.
std::vector<int> ArucoSearch::keep_apart(const std::vector<std::vector<cv::Point2f>>& squares,
                                         const std::vector<int>& perimeters) const {
  const int n = static_cast<int>(squares.size());
  std::vector<int> group(n, -1);
  std::vector<std::vector<int>> groups;
  for (int i = 0; i < n; ++i) {
    bool alone = true;
    for (int j = i + 1; j < n; ++j) {
      const double min_distance =
          double(std::min(perimeters[i], perimeters[j])) * params_->minMarkerDistanceRate;
      for (int first = 0; first < 4; ++first) {
        double distance_sq = 0;
        for (int c = 0; c < 4; ++c) {
          // In float, as detectMarkers sums them: the threshold test must round alike.
          const float dx = squares[i][(c + first) % 4].x - squares[j][c].x;
          const float dy = squares[i][(c + first) % 4].y - squares[j][c].y;
          distance_sq += dx * dx + dy * dy;
        }
        distance_sq /= 4.;
        if (distance_sq >= min_distance * min_distance) continue;
        alone = false;
        if (group[i] < 0 && group[j] < 0) {
          group[i] = group[j] = static_cast<int>(groups.size());
          groups.push_back({i, j});
        } else if (group[i] >= 0 && group[j] < 0) {
          group[j] = group[i];
          groups[group[i]].push_back(j);
        } else if (group[j] >= 0 && group[i] < 0) {
          group[i] = group[j];
          groups[group[j]].push_back(i);
        }
      }
    }
    if (alone && group[i] < 0) {
      group[i] = static_cast<int>(groups.size());
      groups.push_back({i});
    }
  }
  std::vector<int> kept;
  for (const auto& members : groups) {
    int biggest = members[0];
    double biggest_area = cv::contourArea(squares[biggest]);
    for (std::size_t k = 1; k < members.size(); ++k) {
      const double area = cv::contourArea(squares[members[k]]);
      if (area >= biggest_area) {  // a later one of equal area wins, as in detectMarkers
        biggest = members[k];
        biggest_area = area;
      }
    }
    kept.push_back(biggest);
  }
  return kept;
}

// The square's cells, read after removing its perspective: the marker's id and how many
// quarter turns its first corner is from the dictionary's, or -1 when it is not a marker.
int ArucoSearch::identify(const cv::Mat& gray, const std::vector<cv::Point2f>& square,
                          int& rotation) const {
  const auto& p = *params_;
  const int cells = dictionary_->markerSize + 2 * p.markerBorderBits;
  const int cell = p.perspectiveRemovePixelPerCell;
  const int margin = int(p.perspectiveRemoveIgnoredMarginPerCell * cell);
  const int side = cells * cell;
  const float last = static_cast<float>(side - 1);
  const std::vector<cv::Point2f> upright{{0, 0}, {last, 0}, {last, last}, {0, last}};
  cv::Mat marker;
  cv::warpPerspective(gray, marker, cv::getPerspectiveTransform(square, upright),
                      cv::Size(side, side), cv::INTER_NEAREST);

  cv::Mat bits(cells, cells, CV_8UC1, cv::Scalar(0));
  cv::Scalar mean, stddev;
  // Half a cell trimmed off: the warp's edge is noisy.
  cv::meanStdDev(marker(cv::Range(cell / 2, side - cell / 2), cv::Range(cell / 2, side - cell / 2)),
                 mean, stddev);
  if (stddev[0] < p.minOtsuStdDev) {
    bits.setTo(mean[0] > 127 ? 1 : 0);  // all one colour: Otsu would split noise
  } else {
    cv::threshold(marker, marker, 125, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    const int inner = cell - 2 * margin;
    for (int y = 0; y < cells; ++y)
      for (int x = 0; x < cells; ++x) {
        const cv::Mat area = marker(cv::Rect(x * cell + margin, y * cell + margin, inner, inner));
        if (static_cast<std::size_t>(cv::countNonZero(area)) > area.total() / 2)
          bits.at<uchar>(y, x) = 1;
      }
  }

  // The border must be black: white border cells are errors.
  const int b = p.markerBorderBits;
  int border_errors = 0;
  for (int y = 0; y < cells; ++y)
    for (int x = 0; x < cells; ++x)
      if ((y < b || y >= cells - b || x < b || x >= cells - b) && bits.at<uchar>(y, x) != 0)
        ++border_errors;
  const int data = dictionary_->markerSize;
  if (border_errors > int(data * data * p.maxErroneousBitsInBorderRate)) return -1;

  int id = -1;
  if (!dictionary_->identify(bits(cv::Range(b, cells - b), cv::Range(b, cells - b)), id, rotation,
                             p.errorCorrectionRate))
    return -1;
  return id;
}

}  // namespace mxr::marker
