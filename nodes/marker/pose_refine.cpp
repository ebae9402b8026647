#include "nodes/marker/pose_refine.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <vector>

namespace mxr::marker {

namespace {

// The standard normal's density and distribution, tabulated: building the samples needs
// millions of them per frame, and erfc / exp were most of the refinement's time. The pdf
// is interpolated linearly (within 3e-6), the cdf by cubic Hermite with the pdf as its
// slope (within 1e-9).
class NormalTable {
 public:
  NormalTable() {
    for (int k = 0; k <= kSteps; ++k) {
      const double x = -kRange + k * kStep;
      pdf_[k] = std::exp(-0.5 * x * x) / std::sqrt(2 * CV_PI);
      cdf_[k] = 0.5 * std::erfc(-x / std::sqrt(2.0));
    }
  }
  double pdf(double x) const {
    double f;
    const int k = locate(x, f);
    if (k < 0) return 0;
    return pdf_[k] + f * (pdf_[k + 1] - pdf_[k]);
  }
  double cdf(double x) const {
    double f;
    const int k = locate(x, f);
    if (k < 0) return x < 0 ? 0 : 1;
    const double f2 = f * f, f3 = f2 * f;
    return (2 * f3 - 3 * f2 + 1) * cdf_[k] + (f3 - 2 * f2 + f) * kStep * pdf_[k] +
           (-2 * f3 + 3 * f2) * cdf_[k + 1] + (f3 - f2) * kStep * pdf_[k + 1];
  }

 private:
  static constexpr double kRange = 8, kStep = 1.0 / 128;
  static constexpr int kSteps = static_cast<int>(2 * kRange / kStep);
  // Index of the interval holding x and the fraction into it; -1 outside the table.
  static int locate(double x, double& f) {
    const double t = (x + kRange) / kStep;
    if (!(t >= 0 && t < kSteps)) return -1;
    const int k = static_cast<int>(t);
    f = t - k;
    return k;
  }
  double pdf_[kSteps + 1], cdf_[kSteps + 1];
};

const NormalTable& normal() {
  static const NormalTable table;
  return table;
}
double normal_cdf(double x) { return normal().cdf(x); }
double normal_pdf(double x) { return normal().pdf(x); }

// One template sample: its point on the marker plane and, there, the blurred template and
// the blurred weight of what lies outside it (the tag's surroundings).
struct Sample {
  cv::Point3d point;  // marker frame, metres
  double value;       // blurred template, grey levels
  cv::Vec2d grad;     // d value / d (u, v), grey levels per module
  double outside;     // weight of the surroundings, 0..1
  cv::Vec2d outside_grad;
};

// The template blurred by a Gaussian of sigma (su, sv) modules at (u, v) in pixel-edge
// units, exactly: each module is a box, so its blurred weight is a difference of normal
// CDFs per axis.
void blurred_separable(const cv::Mat& t, double u, double v, double su, double sv, Sample& s) {
  int i0 = std::max(0, static_cast<int>(std::floor(u - 4 * su)));
  int i1 = std::min(t.cols - 1, static_cast<int>(std::floor(u + 4 * su)));
  int j0 = std::max(0, static_cast<int>(std::floor(v - 4 * sv)));
  int j1 = std::min(t.rows - 1, static_cast<int>(std::floor(v + 4 * sv)));
  // Per-column weights once, not once per row: the CDFs are most of the cost.
  thread_local std::vector<double> wx, dx;
  wx.resize(std::max(0, i1 - i0 + 1));
  dx.resize(wx.size());
  double sum_x = 0, dsum_x = 0, sum_y = 0, dsum_y = 0;
  for (int i = i0; i <= i1; ++i) {
    wx[i - i0] = normal_cdf((i + 1 - u) / su) - normal_cdf((i - u) / su);
    dx[i - i0] = (normal_pdf((i - u) / su) - normal_pdf((i + 1 - u) / su)) / su;
    sum_x += wx[i - i0];
    dsum_x += dx[i - i0];
  }
  s.value = 0;
  s.grad = {0, 0};
  for (int j = j0; j <= j1; ++j) {
    double wy = normal_cdf((j + 1 - v) / sv) - normal_cdf((j - v) / sv);
    double dy = (normal_pdf((j - v) / sv) - normal_pdf((j + 1 - v) / sv)) / sv;
    sum_y += wy;
    dsum_y += dy;
    const uint8_t* row = t.ptr<uint8_t>(j);
    double value = 0, grad_x = 0;
    for (int i = i0; i <= i1; ++i) {
      value += row[i] * wx[i - i0];
      grad_x += row[i] * dx[i - i0];
    }
    s.value += value * wy;
    s.grad[0] += grad_x * wy;
    s.grad[1] += value * dy;
  }
  s.outside = 1 - sum_x * sum_y;
  s.outside_grad = {-dsum_x * sum_y, -sum_x * dsum_y};
}

// The template blurred by a Gaussian of covariance `c` (modules^2): the image's round blur
// seen on a tilted plane is an ellipse whose axes need not follow the modules'. Split as
// diag(a, b) (1 - rho) + a 1-D Gaussian along (sqrt a, +-sqrt b), rho = |c01| / sqrt(ab):
// the first part exactly as above, the second by quadrature; rho = 0 needs no quadrature.
void blurred_template(const cv::Mat& t, double u, double v, const cv::Matx22d& c, Sample& s) {
  double a = c(0, 0), b = c(1, 1), rho = std::min(std::abs(c(0, 1)) / std::sqrt(a * b), 0.99);
  double su = std::sqrt(a * (1 - rho)), sv = std::sqrt(b * (1 - rho));
  double sd = std::sqrt(rho * (a + b));
  // A 1-D part under a quarter of the separable one changes the blur by under 2 %: fold it
  // in (near head-on tags, whose blur is round on the marker too, skip the quadrature).
  if (sd < 0.25 * std::min(su, sv)) return blurred_separable(t, u, v, std::sqrt(a), std::sqrt(b), s);
  cv::Vec2d dir(std::sqrt(a), c(0, 1) < 0 ? -std::sqrt(b) : std::sqrt(b));
  dir *= sd / cv::norm(dir);
  // Trapezoid rule over z ~ N(0, 1), nodes at most half the separable part's sigma apart.
  double h = std::min(1.0, 0.5 * std::min(su, sv) / std::max(sd, 1e-12));
  int n = static_cast<int>(std::ceil(4 / h));
  h = 4.0 / n;
  Sample sum = s, part = s;
  sum.value = sum.outside = 0;
  sum.grad = sum.outside_grad = {0, 0};
  double total = 0;
  for (int k = -n; k <= n; ++k) {
    double z = k * h, w = std::exp(-0.5 * z * z);
    blurred_separable(t, u + z * dir[0], v + z * dir[1], su, sv, part);
    sum.value += w * part.value;
    sum.grad += w * part.grad;
    sum.outside += w * part.outside;
    sum.outside_grad += w * part.outside_grad;
    total += w;
  }
  s.value = sum.value / total;
  s.grad = sum.grad / total;
  s.outside = sum.outside / total;
  s.outside_grad = sum.outside_grad / total;
}

// True when the template is one grey over the box of half-width r (modules) around (u, v)
// and the box lies inside it: the blurred template is flat there, no sample is needed.
bool flat_around(const cv::Mat& t, double u, double v, double r) {
  int i0 = static_cast<int>(std::floor(u - r)), i1 = static_cast<int>(std::floor(u + r));
  int j0 = static_cast<int>(std::floor(v - r)), j1 = static_cast<int>(std::floor(v + r));
  if (i0 < 0 || j0 < 0 || i1 >= t.cols || j1 >= t.rows) return false;
  const std::uint8_t first = t.at<std::uint8_t>(j0, i0);
  for (int j = j0; j <= j1; ++j) {
    const std::uint8_t* row = t.ptr<std::uint8_t>(j);
    for (int i = i0; i <= i1; ++i)
      if (row[i] != first) return false;
  }
  return true;
}

bool sample_bilinear(const cv::Mat& gray, const cv::Point2d& p, double& out) {
  double fx = std::floor(p.x), fy = std::floor(p.y);
  int x = static_cast<int>(fx), y = static_cast<int>(fy);
  if (!(p.x >= 0 && p.y >= 0) || x + 1 >= gray.cols || y + 1 >= gray.rows) return false;
  double ax = p.x - fx, ay = p.y - fy;
  const uint8_t* r0 = gray.ptr<uint8_t>(y);
  const uint8_t* r1 = gray.ptr<uint8_t>(y + 1);
  out = (1 - ay) * ((1 - ax) * r0[x] + ax * r0[x + 1]) + ay * ((1 - ax) * r1[x] + ax * r1[x + 1]);
  return true;
}

cv::Matx33d skew(const cv::Vec3d& a) { return {0, -a[2], a[1], a[2], 0, -a[0], -a[1], a[0], 0}; }

// d pixel / d camera point, pinhole (the Jacobian ignores distortion; the residuals do not).
cv::Matx23d pinhole_jacobian(const cv::Vec3d& q, const cv::Matx33d& K) {
  double iz = 1 / q[2];
  return {K(0, 0) * iz, 0, -K(0, 0) * q[0] * iz * iz, 0, K(1, 1) * iz, -K(1, 1) * q[1] * iz * iz};
}

struct State {
  cv::Matx33d rotation;
  cv::Vec3d translation;
  double bias = 0, gain = 1;
  double surround = 0;  // the surroundings' grey above bias: unknown, rarely the white border's
};

// Residuals image - (bias + gain * template) at `s`, and their Gauss-Newton normal
// equations over (rotation as a left increment, translation, bias, gain, surround).
using Vec9 = cv::Matx<double, 9, 1>;
struct Normal {
  cv::Matx<double, 9, 9> H = cv::Matx<double, 9, 9>::zeros();
  Vec9 g = Vec9::zeros();
  double cost = 0;  // mean squared residual
  int count = 0;
};

class Alignment {
 public:
  Alignment(const cv::Mat& gray, const CameraIntrinsics& camera, double scale)
      : gray_(gray), camera_(camera), scale_(scale) {}

  void add(const Sample& s) {
    samples_.push_back(s);
    points_.push_back(s.point);
  }
  std::size_t size() const { return samples_.size(); }

  Normal normal_equations(const State& s) {
    project(s);
    Normal n;
    cv::Vec3d du = scale_ * cv::Vec3d(s.rotation(0, 0), s.rotation(1, 0), s.rotation(2, 0));
    cv::Vec3d dv = scale_ * cv::Vec3d(s.rotation(0, 1), s.rotation(1, 1), s.rotation(2, 1));
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      double intensity;
      cv::Vec3d rp = s.rotation * cv::Vec3d(samples_[k].point);
      cv::Vec3d q = rp + s.translation;
      if (q[2] <= 0 || !sample_bilinear(gray_, projected_[k], intensity)) continue;
      const Sample& m = samples_[k];
      double r = intensity - model(s, m);
      cv::Matx23d dx_dq = pinhole_jacobian(q, camera_.K);
      // Template gradient in image pixels: through the inverse of d pixel / d (u, v).
      cv::Vec2d cu = dx_dq * du, cv_ = dx_dq * dv;
      cv::Matx22d a(cu[0], cv_[0], cu[1], cv_[1]);
      cv::Vec2d grad = a.inv().t() * (s.gain * m.grad + s.surround * m.outside_grad);
      cv::Matx23d dx_dw = dx_dq * (-skew(rp));
      Vec9 j;
      for (int c = 0; c < 3; ++c) {
        j(c) = grad[0] * dx_dw(0, c) + grad[1] * dx_dw(1, c);
        j(3 + c) = grad[0] * dx_dq(0, c) + grad[1] * dx_dq(1, c);
      }
      j(6) = -1;
      j(7) = -m.value;
      j(8) = -m.outside;
      n.H += j * j.t();
      n.g += j * r;
      n.cost += r * r;
      ++n.count;
    }
    if (n.count) n.cost /= n.count;
    return n;
  }

  // bias, gain and surround by linear least squares at the pose of `s`.
  void fit_photometry(State& s) {
    project(s);
    cv::Matx33d h = cv::Matx33d::zeros();
    cv::Vec3d b(0, 0, 0);
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      double intensity;
      if (!sample_bilinear(gray_, projected_[k], intensity)) continue;
      cv::Vec3d j(1, samples_[k].value, samples_[k].outside);
      h += j * j.t();
      b += j * intensity;
    }
    cv::Vec3d x;
    if (cv::solve(h, b, x, cv::DECOMP_CHOLESKY)) s.bias = x[0], s.gain = x[1], s.surround = x[2];
  }

 private:
  static double model(const State& s, const Sample& m) {
    return s.bias + s.gain * m.value + s.surround * m.outside;
  }

  void project(const State& s) {
    cv::Vec3d rvec;
    cv::Rodrigues(s.rotation, rvec);
    cv::projectPoints(points_, rvec, s.translation, cv::Mat(camera_.K), camera_.D, projected_);
  }

  const cv::Mat& gray_;
  const CameraIntrinsics& camera_;
  double scale_;
  std::vector<Sample> samples_;
  std::vector<cv::Point3d> points_;
  std::vector<cv::Point2d> projected_;
};

double max_corner_shift(const std::array<cv::Point2f, 4>& a, const std::array<cv::Point2f, 4>& b) {
  double worst = 0;
  for (int i = 0; i < 4; ++i) worst = std::max(worst, double(cv::norm(a[i] - b[i])));
  return worst;
}

}  // namespace

MarkerPose refine_marker_pose(const cv::Mat& gray, const MarkerTemplate& tag, double size,
                              const CameraIntrinsics& camera, const MarkerPose& start,
                              const PoseRefineConfig& config) {
  std::array<cv::Point2f, 4> corners = project_marker(size, start.rotation, start.translation, camera);
  double edge = 0;
  for (int i = 0; i < 4; ++i) edge = std::max(edge, double(cv::norm(corners[i] - corners[(i + 1) % 4])));
  double modules = tag.black_hi - tag.black_lo;
  if (edge < 8 || modules <= 0) return start;

  double scale = size / modules;  // metres per module
  double mid = (tag.black_lo + tag.black_hi) / 2;
  // Pixel area and bilinear sampling add about 1/12 + 1/6 px^2 to the blur's variance.
  double sigma = std::sqrt(config.blur * config.blur + 0.25);
  // A sample with a gradient under 2% of a black-to-white edge's peak tells nothing of pose.
  double min_grad = 0.02 * 255 / (std::sqrt(2 * CV_PI) * sigma);

  Alignment align(gray, camera, scale);
  // Up to the template's outer edge: beyond it the tag's surroundings, of unknown grey.
  double step = modules / edge, lo = step / 2, hi = tag.image.cols;
  for (double v = lo; v <= hi; v += step)
    for (double u = lo; u <= hi; u += step) {
      cv::Vec3d p(scale * (u - mid), scale * (v - mid), 0);
      cv::Vec3d q = start.rotation * p + start.translation;
      if (q[2] <= 0) continue;
      cv::Matx23d dx_dq = pinhole_jacobian(q, camera.K);
      cv::Vec2d cu = dx_dq * (scale * cv::Vec3d(start.rotation(0, 0), start.rotation(1, 0), start.rotation(2, 0)));
      cv::Vec2d cv_ = dx_dq * (scale * cv::Vec3d(start.rotation(0, 1), start.rotation(1, 1), start.rotation(2, 1)));
      cv::Matx22d inv = cv::Matx22d(cu[0], cv_[0], cu[1], cv_[1]).inv();
      // The image blur pulled back onto the marker plane.
      const cv::Matx22d blur = sigma * sigma * inv * inv.t();
      if (flat_around(tag.image, u, v, 4 * std::sqrt(std::max(blur(0, 0), blur(1, 1)) + std::abs(blur(0, 1)))))
        continue;
      Sample s{cv::Point3d(p), 0, {0, 0}, 0, {0, 0}};
      blurred_template(tag.image, u, v, blur, s);
      if (cv::norm(inv.t() * s.grad) < min_grad) continue;
      align.add(s);
    }
  if (align.size() < 64) return start;

  State s{start.rotation, start.translation};
  align.fit_photometry(s);
  Normal cur = align.normal_equations(s);
  int needed = static_cast<int>(align.size() * 0.9);
  if (cur.count < needed) return start;  // the tag is cut by the image border
  for (int it = 0; it < config.max_iterations; ++it) {
    Vec9 delta;
    if (!cv::solve(cur.H, -cur.g, delta, cv::DECOMP_CHOLESKY)) break;
    // Converged: a step this small moves no pixel measurably, so it is not even tried.
    double w = std::sqrt(delta(0) * delta(0) + delta(1) * delta(1) + delta(2) * delta(2));
    double t = std::sqrt(delta(3) * delta(3) + delta(4) * delta(4) + delta(5) * delta(5));
    if (w < 1e-6 && t < 1e-6 * cv::norm(s.translation)) break;
    bool accepted = false;
    for (double f = 1; f >= 0.125 && !accepted; f /= 2) {
      cv::Matx33d rot;
      cv::Rodrigues(cv::Vec3d(f * delta(0), f * delta(1), f * delta(2)), rot);
      State next{rot * s.rotation, s.translation + f * cv::Vec3d(delta(3), delta(4), delta(5)),
                 s.bias + f * delta(6), s.gain + f * delta(7), s.surround + f * delta(8)};
      Normal n = align.normal_equations(next);
      if (n.count >= needed && n.cost <= cur.cost) {
        s = next;
        cur = n;
        accepted = true;
      }
    }
    if (!accepted) break;
  }

  MarkerPose out = start;
  out.rotation = s.rotation;
  out.translation = s.translation;
  if (max_corner_shift(project_marker(size, s.rotation, s.translation, camera), corners) > config.max_shift)
    return start;
  return out;
}

}  // namespace mxr::marker
