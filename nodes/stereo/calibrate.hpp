// Chessboard stereo calibration (thesis 2.4.7, 2.5.6, 2.5.7): corners found with
// sub-pixel refinement in both views, each camera calibrated alone (Zhang), then the pair
// jointly (cv::stereoCalibrate, intrinsics refined), and Bouguet rectification
// (cv::stereoRectify with zero disparity at infinity).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "nodes/types.hpp"

namespace mxr::stereo {

struct CalibrationSettings {
  cv::Size board{9, 6};  // inner corners per row, per column
  double square = 0.025; // metres
  int min_views = 5;
  double alpha = 0;      // stereoRectify free scaling (-1 = OpenCV's default)
  double max_view_error = 1.0;  // px; views above are dropped and the rig solved again (0 = off)
};

// The views where both cameras found the board.
struct ChessboardViews {
  cv::Size image_size;
  std::vector<std::vector<cv::Point2f>> left, right;
  std::vector<std::int64_t> seq;  // which input pair each came from
  int offered = 0;                // pairs seen
};

// The board's inner corners in a grey image, refined to sub-pixel; false if not found.
bool find_chessboard(const cv::Mat& grey, cv::Size board, std::vector<cv::Point2f>& corners);

// Adds the pair when both views show the whole board; returns whether it did. Throws
// mxr::Error when the pair's sizes differ from each other or from earlier pairs.
bool add_view(ChessboardViews& views, const cv::Mat& left_grey, const cv::Mat& right_grey,
              cv::Size board, std::int64_t seq);

struct Calibration {
  Rig rig;                          // with rectification maps
  ChessboardViews views;            // the views the rig was solved from
  std::vector<std::int64_t> dropped;  // seq of the views left out (max_view_error)
  std::vector<double> view_errors;  // RMS reprojection error per used view, px (both cameras)
  double rms_left = 0, rms_right = 0;  // each camera's own calibration RMS, px
  // |y_left - y_right| of the rectified corners, px: how well rows line up.
  double row_error_mean = 0, row_error_max = 0;
};

// Throws mxr::Error when there are fewer than settings.min_views views. Views whose RMS
// error is above settings.max_view_error are dropped once (if min_views remain).
Calibration calibrate_stereo(const ChessboardViews& views, const CalibrationSettings& settings);

// Rectification maps (cv::remap's fast CV_16SC2 form) from the rig's K, D, R, P.
void build_rectify_maps(Rig& rig);

// Mean and largest |y_left - y_right| of matching corners after rectification.
void row_alignment(const Rig& rig, const ChessboardViews& views, double& mean, double& max);

}  // namespace mxr::stereo
