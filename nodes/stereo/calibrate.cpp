#include "nodes/stereo/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "nodes/stereo/nodes.hpp"
#include "nodes/stereo/rig_io.hpp"
#include "runtime/error.hpp"

namespace mxr::stereo {

bool find_chessboard(const cv::Mat& grey, cv::Size board, std::vector<cv::Point2f>& corners) {
  corners.clear();
  // The sector-based detector (Duda & Frese 2018) rather than findChessboardCorners +
  // an 11 px cornerSubPix: on OpenCV's set the latter put three corners of pair 05 up to
  // 3.6 px off their rectified row (calibration RMS 0.27 px, one view dropped); this gives
  // 0.67 px at worst, RMS 0.22 px, every view kept. A small sub-pixel window then stays
  // within the squares around each corner.
  if (!cv::findChessboardCornersSB(grey, board, corners,
                                   cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY))
    return false;
  cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
  return true;
}

bool add_view(ChessboardViews& views, const cv::Mat& left_grey, const cv::Mat& right_grey,
              cv::Size board, std::int64_t seq) {
  if (left_grey.size() != right_grey.size())
    throw Error("calibration pair " + std::to_string(seq) + ": left is " +
                std::to_string(left_grey.cols) + "x" + std::to_string(left_grey.rows) +
                ", right is " + std::to_string(right_grey.cols) + "x" +
                std::to_string(right_grey.rows));
  if (views.offered > 0 && left_grey.size() != views.image_size)
    throw Error("calibration pair " + std::to_string(seq) + " is " +
                std::to_string(left_grey.cols) + "x" + std::to_string(left_grey.rows) +
                ", earlier pairs were " + std::to_string(views.image_size.width) + "x" +
                std::to_string(views.image_size.height));
  views.image_size = left_grey.size();
  ++views.offered;
  std::vector<cv::Point2f> l, r;
  if (!find_chessboard(left_grey, board, l) || !find_chessboard(right_grey, board, r)) return false;
  views.left.push_back(std::move(l));
  views.right.push_back(std::move(r));
  views.seq.push_back(seq);
  return true;
}

void build_rectify_maps(Rig& rig) {
  cv::initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, rig.image_size, CV_16SC2, rig.map1x,
                              rig.map1y);
  cv::initUndistortRectifyMap(rig.K2, rig.D2, rig.R2, rig.P2, rig.image_size, CV_16SC2, rig.map2x,
                              rig.map2y);
}

void row_alignment(const Rig& rig, const ChessboardViews& views, double& mean, double& max) {
  double sum = 0;
  std::size_t n = 0;
  max = 0;
  for (std::size_t v = 0; v < views.left.size(); ++v) {
    std::vector<cv::Point2f> l, r;
    cv::undistortPoints(views.left[v], l, rig.K1, rig.D1, rig.R1, rig.P1);
    cv::undistortPoints(views.right[v], r, rig.K2, rig.D2, rig.R2, rig.P2);
    for (std::size_t i = 0; i < l.size(); ++i) {
      const double e = std::abs(l[i].y - r[i].y);
      sum += e;
      max = std::max(max, e);
      ++n;
    }
  }
  mean = n ? sum / n : 0;
}

namespace {

Calibration solve(const ChessboardViews& views, const CalibrationSettings& settings) {
  const int n = static_cast<int>(views.left.size());
  std::vector<cv::Point3f> board;
  for (int y = 0; y < settings.board.height; ++y)
    for (int x = 0; x < settings.board.width; ++x)
      board.emplace_back(static_cast<float>(x * settings.square),
                         static_cast<float>(y * settings.square), 0.f);
  const std::vector<std::vector<cv::Point3f>> objects(n, board);

  Calibration c;
  c.views = views;
  Rig& rig = c.rig;
  rig.image_size = views.image_size;
  // Each camera alone first: a good start for the joint problem.
  std::vector<cv::Mat> rvecs, tvecs;
  c.rms_left = cv::calibrateCamera(objects, views.left, rig.image_size, rig.K1, rig.D1, rvecs, tvecs);
  c.rms_right =
      cv::calibrateCamera(objects, views.right, rig.image_size, rig.K2, rig.D2, rvecs, tvecs);
  cv::Mat per_view;
  rig.rms = cv::stereoCalibrate(
      objects, views.left, views.right, rig.K1, rig.D1, rig.K2, rig.D2, rig.image_size, rig.R,
      rig.T, rig.E, rig.F, per_view, cv::CALIB_USE_INTRINSIC_GUESS,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-6));
  for (int v = 0; v < per_view.rows; ++v)
    c.view_errors.push_back(std::hypot(per_view.at<double>(v, 0), per_view.at<double>(v, 1)) /
                            std::sqrt(2.0));
  cv::stereoRectify(rig.K1, rig.D1, rig.K2, rig.D2, rig.image_size, rig.R, rig.T, rig.R1, rig.R2,
                    rig.P1, rig.P2, rig.Q, cv::CALIB_ZERO_DISPARITY, settings.alpha);
  build_rectify_maps(rig);
  row_alignment(rig, views, c.row_error_mean, c.row_error_max);
  return c;
}

}  // namespace

Calibration calibrate_stereo(const ChessboardViews& views, const CalibrationSettings& settings) {
  const int n = static_cast<int>(views.left.size());
  if (n < settings.min_views)
    throw Error("stereo calibration: the board was found in both views of " + std::to_string(n) +
                " of " + std::to_string(views.offered) + " pairs, min_views is " +
                std::to_string(settings.min_views));
  Calibration first = solve(views, settings);
  if (settings.max_view_error <= 0) return first;
  // Views that fit far worse than the rest (a corner found in the wrong place, motion
  // blur) are left out once and the rig solved again, if enough views remain.
  ChessboardViews kept;
  kept.image_size = views.image_size;
  kept.offered = views.offered;
  std::vector<std::int64_t> dropped;
  for (int v = 0; v < n; ++v) {
    if (first.view_errors[v] > settings.max_view_error) {
      dropped.push_back(views.seq[v]);
      continue;
    }
    kept.left.push_back(views.left[v]);
    kept.right.push_back(views.right[v]);
    kept.seq.push_back(views.seq[v]);
  }
  if (dropped.empty() || static_cast<int>(kept.left.size()) < settings.min_views) return first;
  Calibration second = solve(kept, settings);
  second.dropped = std::move(dropped);
  return second;
}

// stereo.calibrate

NodeSpec CalibrateNode::spec() {
  return NodeSpec("stereo.calibrate",
                  "Chessboard stereo calibration and Bouguet rectification (thesis 2.4.7, 2.5.6)")
      .input(kLeft, "image.bgr8", "left view of the chessboard")
      .input(kRight, "image.bgr8", "right view, same instant")
      .output(kRig, "rig", "the calibrated rig, at end of stream")
      .param(kBoard, {9, 6}, "inner corners [per row, per column]")
      .check([](const json& v) -> std::string {
        return v.size() == 2 && v[0].get<std::int64_t>() >= 2 && v[1].get<std::int64_t>() >= 2
                   ? ""
                   : "must be [cols, rows] with both >= 2";
      })
      .param(kSquare, 0.025, "chessboard square edge")
      .range(1e-6, std::nullopt)
      .unit("m")
      .param(kMinViews, 5, "fewest pairs with the board in both views")
      .range(3, std::nullopt)
      .param(kMaxViewError, 1.0,
             "views whose RMS error exceeds this are dropped and the rig solved again (0 = keep all)")
      .range(0, std::nullopt)
      .unit("px")
      .param(kAlpha, 0.0,
             "rectification scaling: 0 = only valid pixels, 1 = all pixels, -1 = OpenCV default")
      .range(-1, 1)
      .param(kPath, "", "rig file to write (.yml / .yaml / .xml; \"\" = none)")
      .param(kReport, "", "JSON report: RMS, per-view errors, row alignment");
}

void CalibrateNode::open(const Params& p, OpenContext&) {
  const std::vector<int> board = p.get(kBoard);
  settings_.board = {board[0], board[1]};
  settings_.square = p.get(kSquare);
  settings_.min_views = p.get(kMinViews);
  settings_.alpha = p.get(kAlpha);
  settings_.max_view_error = p.get(kMaxViewError);
  out_ = p.get(kPath);
  report_ = p.get(kReport);
  views_ = ChessboardViews{};
}

void CalibrateNode::process(Context& ctx) {
  const cv::Mat &left = ctx.in(kLeft), &right = ctx.in(kRight);
  auto grey = [](const cv::Mat& in, cv::Mat& buffer) -> const cv::Mat& {
    if (in.type() == CV_8UC1) return in;
    if (in.type() != CV_8UC3) throw Error("calibration needs 8-bit BGR or grey images");
    cv::cvtColor(in, buffer, cv::COLOR_BGR2GRAY);
    return buffer;
  };
  add_view(views_, grey(left, left_grey_), grey(right, right_grey_), settings_.board, ctx.seq());
}

void CalibrateNode::close(Context& ctx) {
  Calibration c = calibrate_stereo(views_, settings_);
  if (!out_.empty()) save_rig(out_, c.rig);
  if (!report_.empty()) {
    json views = json::array();
    for (std::size_t i = 0; i < c.view_errors.size(); ++i)
      views.push_back({{"seq", c.views.seq[i]}, {"rms", c.view_errors[i]}});
    json j = {{"pairs", views_.offered},
              {"views_found", views_.left.size()},
              {"views_used", c.views.left.size()},
              {"views_dropped", c.dropped},
              {"rms", c.rig.rms},
              {"rms_left_alone", c.rms_left},
              {"rms_right_alone", c.rms_right},
              {"row_error_mean", c.row_error_mean},
              {"row_error_max", c.row_error_max},
              {"focal", c.rig.focal()},
              {"baseline", c.rig.baseline()},
              {"views", views}};
    const std::filesystem::path parent = std::filesystem::path(report_).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    std::ofstream file(report_);
    file << j.dump(2) << "\n";
    if (!file) throw Error("cannot write report '" + report_ + "'");
  }
  ctx.emit(kRig, std::move(c.rig));
}

}  // namespace mxr::stereo
