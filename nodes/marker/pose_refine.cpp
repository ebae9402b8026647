#include "nodes/marker/pose_refine.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <vector>

namespace mxr::marker {

namespace {

// The standard normal's distribution and density, tabulated: building the samples needs
// hundreds of thousands of them per frame. The density is interpolated linearly (within
// 3e-6), the distribution by cubic Hermite with the density as its slope (within 1e-9).
class NormalTable {
 public:
  NormalTable() {
    for (int k = 0; k <= kSteps; ++k) {
      const double x = -kRange + k * kStep;
      pdf_[k] = std::exp(-0.5 * x * x) / std::sqrt(2 * CV_PI);
      cdf_[k] = 0.5 * std::erfc(-x / std::sqrt(2.0));
    }
  }
  // Both at x.
  void at(double x, double& cdf, double& pdf) const {
    const double t = (x + kRange) / kStep;
    if (!(t >= 0 && t < kSteps)) {
      cdf = x < 0 ? 0 : 1;
      pdf = 0;
      return;
    }
    const int k = static_cast<int>(t);
    const double f = t - k, f2 = f * f, f3 = f2 * f;
    pdf = pdf_[k] + f * (pdf_[k + 1] - pdf_[k]);
    cdf = (2 * f3 - 3 * f2 + 1) * cdf_[k] + (f3 - 2 * f2 + f) * kStep * pdf_[k] +
          (-2 * f3 + 3 * f2) * cdf_[k + 1] + (f3 - f2) * kStep * pdf_[k + 1];
  }

 private:
  static constexpr double kRange = 8, kStep = 1.0 / 128;
  static constexpr int kSteps = static_cast<int>(2 * kRange / kStep);
  double pdf_[kSteps + 1], cdf_[kSteps + 1];
};

// floor() without a libm call (x86-64's baseline has no SSE4.1 rounding instruction).
inline int floor_int(double x) {
  const int i = static_cast<int>(x);
  return i - (x < i);
}

const NormalTable& normal_table() {
  static const NormalTable table;
  return table;
}

// The template blurred by a Gaussian at a point, and the blurred weight of what lies
// outside it (the tag's surroundings), with their gradients in template units.
struct Blurred {
  double value = 0;  // grey levels
  cv::Vec2d grad;    // per module
  double outside = 0;
  cv::Vec2d outside_grad;
};

constexpr int kMaxModules = 16;  // template edge (ArUco 7x7 with border and quiet zone: 11)
constexpr int kMaxTerms = 12;    // of the correlation series below

// One axis of the blur at one position x (pixel-edge units, modules) with sigma s: the
// modules within 4 sigma, their weights (differences of the normal CDF at the module
// boundaries) and derivatives along x, and at each boundary b the Hermite functions
// phi(X) He_k(X), X = (b - x) / s, k = 0..terms, for the correlation.
struct Axis {
  int first = 0, count = 0;  // modules [first, first + count)
  double sigma = 1;
  double clearance = 0;      // distance to the nearest module boundary, in sigmas
  double sum = 0, dsum = 0;  // the weights' sum and its derivative
  std::array<double, kMaxModules> w, dw;
  std::array<std::array<double, kMaxTerms + 1>, kMaxModules + 1> hermite;  // per boundary first..first+count

  void set(const NormalTable& table, double x, double s, int n, int terms) {
    first = std::max(0, floor_int(x - 4 * s));
    count = std::max(0, std::min(n - 1, floor_int(x + 4 * s)) - first + 1);
    sigma = s;
    sum = dsum = 0;
    const double inv_s = 1 / s;
    const double f = x - floor_int(x);
    clearance = std::min(f, 1 - f) * inv_s;
    double cdf0, pdf0;
    boundary(table, (first - x) * inv_s, terms, 0, cdf0, pdf0);
    for (int k = 0; k < count; ++k) {
      double cdf1, pdf1;
      boundary(table, (first + k + 1 - x) * inv_s, terms, k + 1, cdf1, pdf1);
      w[k] = cdf1 - cdf0;
      dw[k] = (pdf0 - pdf1) * inv_s;
      sum += w[k];
      dsum += dw[k];
      cdf0 = cdf1;
      pdf0 = pdf1;
    }
  }

 private:
  void boundary(const NormalTable& table, double X, int terms, int index, double& cdf, double& pdf) {
    table.at(X, cdf, pdf);
    std::array<double, kMaxTerms + 1>& h = hermite[index];
    if (terms == 0) return;
    // He_0 = 1, He_1 = X, He_k+1 = X He_k - k He_k-1, times the density.
    double prev = pdf, cur = X * pdf;
    h[0] = prev;
    h[1] = cur;
    for (int k = 1; k < terms; ++k) {
      const double next = X * cur - k * prev;
      prev = cur;
      cur = next;
      h[k + 1] = cur;
    }
  }
};

// The template of one tag blurred by Gaussians, exactly: each module is a box, so under
// a Gaussian its blurred weight is a difference of normal CDFs per axis (the separable
// part), plus, where the Gaussian's axes do not follow the modules' (a tilted plane sees
// the image's round blur as a slanted ellipse), a correction at each module corner. By
// Mehler's expansion of the bivariate normal CDF with correlation rho,
//   Phi2(X, Y; rho) = Phi(X) Phi(Y) + sum_k>=1 rho^k / k! phi(X) He_k-1(X) phi(Y) He_k-1(Y),
// and the template is a sum of quadrants at its corners, weighted by the mixed second
// difference of the module values there (zero along straight edges). The series
// converges fast for |rho| <= 0.6 (within 2.4e-5 of the contrast with 12 terms,
// measured against quadrature); tags tilted beyond, near grazing, use quadrature.
class TemplateBlur {
 public:
  explicit TemplateBlur(const cv::Mat& tag)
      : tag_(tag),
        table_(normal_table()),
        corner_(tag.rows + 1, tag.cols + 1, CV_64F),
        inside_corner_(tag.rows + 1, tag.cols + 1, CV_64F) {
    const auto at = [&](int i, int j, bool inside) -> double {
      if (i < 0 || j < 0 || i >= tag.cols || j >= tag.rows) return 0;
      return inside ? 1 : tag.at<std::uint8_t>(j, i);
    };
    for (int c = 0; c <= tag.rows; ++c)
      for (int b = 0; b <= tag.cols; ++b)
        for (bool inside : {false, true})
          (inside ? inside_corner_ : corner_).at<double>(c, b) =
              at(b - 1, c - 1, inside) - at(b, c - 1, inside) - at(b - 1, c, inside) + at(b, c, inside);
  }

  const NormalTable& table() const { return table_; }

  // Correlation series terms for a correlation rho: until |rho|^k / sqrt(k!) < 1e-6; -1
  // when the series is not used (|rho| > 0.6).
  static int terms_for(double rho) {
    const double r = std::abs(rho);
    if (r > 0.6) return -1;
    double bound = 1;
    for (int k = 1; k <= kMaxTerms; ++k) {
      bound *= r / std::sqrt(k);
      if (bound < 1e-6) return k;
    }
    return kMaxTerms;
  }

  // A module corner where the template is not a straight edge: its mixed second
  // differences of the values and of the insideness.
  struct Corner {
    int b, c;  // boundary indices along u and v
    double value, inside;
  };
  // The corners in the box of half-width r (modules) around (u, v): only near them does
  // the correlation change the blurred template.
  void corners_near(double u, double v, double r, std::vector<Corner>& out) const {
    out.clear();
    const int b0 = std::max(0, floor_int(u - r) + 1), b1 = std::min(tag_.cols, floor_int(u + r));
    const int c0 = std::max(0, floor_int(v - r) + 1), c1 = std::min(tag_.rows, floor_int(v + r));
    for (int c = c0; c <= c1; ++c)
      for (int b = b0; b <= b1; ++b) {
        const double d = corner_.at<double>(c, b), di = inside_corner_.at<double>(c, b);
        if (d != 0 || di != 0) out.push_back({b, c, d, di});
      }
  }

  // The blurred template at the position whose axes are `x`, `y` (set with `terms`
  // Hermite terms), correlation rho: the separable part, and the series at `corners`.
  // coeff[k] = rho^k / k!.
  Blurred at(const Axis& x, const Axis& y, const std::vector<Corner>& corners, const double* coeff,
             int terms) const {
    Blurred b = separable(x, y);
    for (const Corner& k : corners) {
      const int ib = k.b - x.first, jb = k.c - y.first;
      if (ib < 0 || ib > x.count || jb < 0 || jb > y.count) continue;  // beyond 4 sigma
      const std::array<double, kMaxTerms + 1>& hx = x.hermite[ib];
      const std::array<double, kMaxTerms + 1>& hy = y.hermite[jb];
      double s = 0, su = 0, sv = 0;
      for (int n = 1; n <= terms; ++n) {
        s += coeff[n] * hx[n - 1] * hy[n - 1];
        su += coeff[n] * hx[n] * hy[n - 1];
        sv += coeff[n] * hx[n - 1] * hy[n];
      }
      su /= x.sigma;
      sv /= y.sigma;
      b.value += k.value * s;
      b.grad += k.value * cv::Vec2d(su, sv);
      b.outside -= k.inside * s;
      b.outside_grad -= k.inside * cv::Vec2d(su, sv);
    }
    return b;
  }

  // At (u, v) under covariance `c` (modules^2) with |rho| > 0.6: c is split as
  // diag(a, b) (1 - rho) + a 1-D Gaussian along (sqrt a, +-sqrt b), the first part
  // exactly, the second by the trapezoid rule, nodes at most half the first's sigma apart.
  Blurred by_quadrature(double u, double v, const cv::Matx22d& c) {
    const double a = c(0, 0), d = c(1, 1), rho = std::min(std::abs(c(0, 1)) / std::sqrt(a * d), 0.99);
    const double su = std::sqrt(a * (1 - rho)), sv = std::sqrt(d * (1 - rho)), sd = std::sqrt(rho * (a + d));
    cv::Vec2d dir(std::sqrt(a), c(0, 1) < 0 ? -std::sqrt(d) : std::sqrt(d));
    dir *= sd / cv::norm(dir);
    const int n = static_cast<int>(std::ceil(8 * sd / std::min(su, sv)));
    Blurred sum;
    double total = 0;
    for (int k = -n; k <= n; ++k) {
      const double z = k * 4.0 / n, w = std::exp(-0.5 * z * z);
      x_.set(table_, u + z * dir[0], su, tag_.cols, 0);
      y_.set(table_, v + z * dir[1], sv, tag_.rows, 0);
      const Blurred part = separable(x_, y_);
      sum.value += w * part.value;
      sum.grad += w * part.grad;
      sum.outside += w * part.outside;
      sum.outside_grad += w * part.outside_grad;
      total += w;
    }
    sum.value /= total;
    sum.grad /= total;
    sum.outside /= total;
    sum.outside_grad /= total;
    return sum;
  }

 private:
  Blurred separable(const Axis& x, const Axis& y) const {
    Blurred b;
    for (int j = 0; j < y.count; ++j) {
      const std::uint8_t* row = tag_.ptr<std::uint8_t>(y.first + j) + x.first;
      double value = 0, grad_u = 0;
      for (int i = 0; i < x.count; ++i) {
        value += row[i] * x.w[i];
        grad_u += row[i] * x.dw[i];
      }
      b.value += value * y.w[j];
      b.grad[0] += grad_u * y.w[j];
      b.grad[1] += value * y.dw[j];
    }
    b.outside = 1 - x.sum * y.sum;
    b.outside_grad = {-x.dsum * y.sum, -x.sum * y.dsum};
    return b;
  }

  const cv::Mat& tag_;
  const NormalTable& table_;
  cv::Mat corner_, inside_corner_;  // mixed second differences at module corners: values, insideness
  Axis x_, y_;                      // scratch of by_quadrature
};

// True when the template is one grey over the box of half-width r (modules) around (u, v)
// and the box lies inside it: the blurred template is flat there, no sample is needed.
bool flat_around(const cv::Mat& t, double u, double v, double r) {
  const int i0 = floor_int(u - r), i1 = floor_int(u + r);
  const int j0 = floor_int(v - r), j1 = floor_int(v + r);
  if (i0 < 0 || j0 < 0 || i1 >= t.cols || j1 >= t.rows) return false;
  const std::uint8_t first = t.at<std::uint8_t>(j0, i0);
  for (int j = j0; j <= j1; ++j) {
    const std::uint8_t* row = t.ptr<std::uint8_t>(j);
    for (int i = i0; i <= i1; ++i)
      if (row[i] != first) return false;
  }
  return true;
}

inline bool sample_bilinear(const cv::Mat& gray, double px, double py, double& out) {
  if (!(px >= 0 && py >= 0)) return false;
  const int x = static_cast<int>(px), y = static_cast<int>(py);  // floor, as px, py >= 0
  if (x + 1 >= gray.cols || y + 1 >= gray.rows) return false;
  const double ax = px - x, ay = py - y;
  const std::uint8_t* r0 = gray.ptr<std::uint8_t>(y) + x;
  const std::uint8_t* r1 = r0 + gray.step[0];
  out = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
  return true;
}

struct State {
  cv::Matx33d rotation;
  cv::Vec3d translation;
  double bias = 0, gain = 1;
  double surround = 0;  // the surroundings' grey above bias: unknown, rarely the white border's
};

using Vec9 = cv::Matx<double, 9, 1>;
using Mat9 = cv::Matx<double, 9, 9>;

// The residuals image - (bias + gain * template + surround * outside) at a state.
struct Residuals {
  Vec9 g = Vec9::zeros();  // J^T r
  double cost = 0;         // mean squared residual
  int count = 0;           // samples inside the image
};

// The template samples as columns, one array per quantity, so that the passes over them
// vectorise (all but the bilinear lookups).
struct Samples {
  // Constant over the alignment. The point on the marker plane (metres, z = 0); the
  // model's basis there: blurred template (grey levels), weight of the surroundings and
  // their gradients per module; the lens, linearised at the start pose: pixel = offset +
  // lens (x / z, y / z) of the camera point, exact without distortion, with it second
  // order: 1e-3 px after 1 px of motion at the corners of OpenCV's sample ArUco camera.
  std::vector<double> x, y, value, outside, grad_u, grad_v, outside_grad_u, outside_grad_v;
  std::vector<double> offset_x, offset_y, lens00, lens01, lens10, lens11;
  // d model intensity / d (rotation increment, translation) at the last linearisation.
  std::array<std::vector<double>, 6> jacobian;
  // Per pass: where each sample lands, the image there, and 1 / 0 for inside / outside.
  std::vector<double> px, py, intensity, inside;

  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // the points' bounding box

  std::size_t size() const { return x.size(); }
  void add(double sx, double sy, const Blurred& b) {
    if (x.empty()) x_min = x_max = sx, y_min = y_max = sy;
    x_min = std::min(x_min, sx), x_max = std::max(x_max, sx);
    y_min = std::min(y_min, sy), y_max = std::max(y_max, sy);
    x.push_back(sx);
    y.push_back(sy);
    value.push_back(b.value);
    outside.push_back(b.outside);
    grad_u.push_back(b.grad[0]);
    grad_v.push_back(b.grad[1]);
    outside_grad_u.push_back(b.outside_grad[0]);
    outside_grad_v.push_back(b.outside_grad[1]);
  }
  // Empty, keeping the columns' memory.
  void clear() {
    for (std::vector<double>* v : {&x, &y, &value, &outside, &grad_u, &grad_v, &outside_grad_u, &outside_grad_v})
      v->clear();
  }
  void allocate() {
    const std::size_t n = size();
    for (std::vector<double>* v : {&offset_x, &offset_y, &lens00, &lens01, &lens10, &lens11, &px, &py, &intensity, &inside})
      v->assign(n, 0);
    for (std::vector<double>& v : jacobian) v.assign(n, 0);
  }
};

// The kernels: plain loops over the columns, compiled for AVX2 beside the baseline (picked
// at load time). The columns are distinct arrays (ivdep: no aliasing to check for); sums
// are kept in 4 running lanes, so they vectorise without reordering what the compiler
// may not.
#define MXR_REFINE_CLONES __attribute__((target_clones("avx2", "default")))
constexpr int kLanes = 4;

// px, py of every sample at the pose (R, t), all in front of the camera (in_front).
MXR_REFINE_CLONES
void project(Samples& m, const cv::Matx33d& R, const cv::Vec3d& t) {
  const std::size_t n = m.size();
  const double* x = m.x.data();
  const double* y = m.y.data();
  const double *ox = m.offset_x.data(), *oy = m.offset_y.data();
  const double *l00 = m.lens00.data(), *l01 = m.lens01.data();
  const double *l10 = m.lens10.data(), *l11 = m.lens11.data();
  double *px = m.px.data(), *py = m.py.data();
  const double r00 = R(0, 0), r01 = R(0, 1), r10 = R(1, 0), r11 = R(1, 1), r20 = R(2, 0), r21 = R(2, 1);
  const double t0 = t[0], t1 = t[1], t2 = t[2];
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    const double q0 = r00 * x[k] + r01 * y[k] + t0, q1 = r10 * x[k] + r11 * y[k] + t1;
    const double q2 = r20 * x[k] + r21 * y[k] + t2;
    const double iz = 1 / q2, nx = q0 * iz, ny = q1 * iz;
    px[k] = ox[k] + l00[k] * nx + l01[k] * ny;
    py[k] = oy[k] + l10[k] * nx + l11[k] * ny;
  }
}

// intensity and inside of every sample from px, py (bilinear; off the image: inside 0).
void sample(Samples& m, const cv::Mat& gray) {
  const std::size_t n = m.size();
  const int cols = gray.cols, rows = gray.rows;
  const std::size_t stride = gray.step[0];
  for (std::size_t k = 0; k < n; ++k) {
    const double px = m.px[k], py = m.py[k];
    m.inside[k] = 0;
    m.intensity[k] = 0;
    if (!(px >= 0 && py >= 0)) continue;
    const int x = static_cast<int>(px), y = static_cast<int>(py);  // floor, as px, py >= 0
    if (x + 1 >= cols || y + 1 >= rows) continue;
    const double ax = px - x, ay = py - y;
    const std::uint8_t* r0 = gray.ptr<std::uint8_t>(y) + x;
    const std::uint8_t* r1 = r0 + stride;
    m.intensity[k] = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
    m.inside[k] = 1;
  }
}

// J^T r, the sum of r^2 and the count over the samples inside, at the photometry of `s`.
MXR_REFINE_CLONES
Residuals accumulate(const Samples& m, double bias, double gain, double surround) {
  const std::size_t n = m.size();
  const double *in = m.inside.data(), *im = m.intensity.data();
  const double *v = m.value.data(), *o = m.outside.data();
  const double *j0 = m.jacobian[0].data(), *j1 = m.jacobian[1].data();
  const double *j2 = m.jacobian[2].data(), *j3 = m.jacobian[3].data();
  const double *j4 = m.jacobian[4].data(), *j5 = m.jacobian[5].data();
  double sum[11][kLanes] = {};
  std::size_t k = 0;
  const auto add = [&](std::size_t i, int l) {
    const double r = in[i] * (im[i] - (bias + gain * v[i] + surround * o[i]));
    sum[0][l] += j0[i] * r;
    sum[1][l] += j1[i] * r;
    sum[2][l] += j2[i] * r;
    sum[3][l] += j3[i] * r;
    sum[4][l] += j4[i] * r;
    sum[5][l] += j5[i] * r;
    sum[6][l] -= r;
    sum[7][l] -= v[i] * r;
    sum[8][l] -= o[i] * r;
    sum[9][l] += r * r;
    sum[10][l] += in[i];
  };
  for (; k + kLanes <= n; k += kLanes)
    for (int l = 0; l < kLanes; ++l) add(k + l, l);
  for (; k < n; ++k) add(k, 0);
  Residuals out;
  for (int c = 0; c < 9; ++c) out.g(c) = (sum[c][0] + sum[c][1]) + (sum[c][2] + sum[c][3]);
  out.count = static_cast<int>((sum[10][0] + sum[10][1]) + (sum[10][2] + sum[10][3]));
  if (out.count) out.cost = ((sum[9][0] + sum[9][1]) + (sum[9][2] + sum[9][3])) / out.count;
  return out;
}

// Each sample's pose Jacobian at `s`, all in front of the camera (du, dv: the marker's u
// and v axes in the camera frame, metres per module).
MXR_REFINE_CLONES
void jacobians(Samples& m, const State& s, const cv::Vec3d& du, const cv::Vec3d& dv) {
  const std::size_t n = m.size();
  const double *x = m.x.data(), *y = m.y.data();
  const double *gu_ = m.grad_u.data(), *gv_ = m.grad_v.data();
  const double *ogu = m.outside_grad_u.data(), *ogv = m.outside_grad_v.data();
  const double *l00 = m.lens00.data(), *l01 = m.lens01.data();
  const double *l10 = m.lens10.data(), *l11 = m.lens11.data();
  double *j0 = m.jacobian[0].data(), *j1 = m.jacobian[1].data();
  double *j2 = m.jacobian[2].data(), *j3 = m.jacobian[3].data();
  double *j4 = m.jacobian[4].data(), *j5 = m.jacobian[5].data();
  const cv::Matx33d& R = s.rotation;
  const double r00 = R(0, 0), r01 = R(0, 1), r10 = R(1, 0), r11 = R(1, 1), r20 = R(2, 0), r21 = R(2, 1);
  const double t0 = s.translation[0], t1 = s.translation[1], t2 = s.translation[2];
  const double gain = s.gain, surround = s.surround;
#pragma GCC ivdep
  for (std::size_t k = 0; k < n; ++k) {
    const double rp0 = r00 * x[k] + r01 * y[k], rp1 = r10 * x[k] + r11 * y[k], rp2 = r20 * x[k] + r21 * y[k];
    const double q2 = rp2 + t2, iz = 1 / q2, nx = (rp0 + t0) * iz, ny = (rp1 + t1) * iz;
    // d pixel / d camera point: the lens times d (x / z, y / z) / d q.
    const double a0 = l00[k] * iz, a1 = l01[k] * iz, a2 = -(l00[k] * nx + l01[k] * ny) * iz;
    const double b0 = l10[k] * iz, b1 = l11[k] * iz, b2 = -(l10[k] * nx + l11[k] * ny) * iz;
    // d pixel / d (u, v), and the template's gradient in image pixels through its inverse.
    const double pu = a0 * du[0] + a1 * du[1] + a2 * du[2], qu = b0 * du[0] + b1 * du[1] + b2 * du[2];
    const double pv = a0 * dv[0] + a1 * dv[1] + a2 * dv[2], qv = b0 * dv[0] + b1 * dv[1] + b2 * dv[2];
    const double gu = gain * gu_[k] + surround * ogu[k], gv = gain * gv_[k] + surround * ogv[k];
    const double idet = 1 / (pu * qv - pv * qu);
    const double gx = (qv * gu - qu * gv) * idet, gy = (pu * gv - pv * gu) * idet;
    // d intensity / d translation, and / d rotation increment = rp x that.
    const double jt0 = gx * a0 + gy * b0, jt1 = gx * a1 + gy * b1, jt2 = gx * a2 + gy * b2;
    j0[k] = rp1 * jt2 - rp2 * jt1;
    j1[k] = rp2 * jt0 - rp0 * jt2;
    j2[k] = rp0 * jt1 - rp1 * jt0;
    j3[k] = jt0;
    j4[k] = jt1;
    j5[k] = jt2;
  }
}

// Sum of J J^T over the samples inside, J = (jacobian, -1, -value, -outside), a chunk of
// samples at a time, so the 45 products of columns stay in the L1 cache.
MXR_REFINE_CLONES
Mat9 normal_matrix(const Samples& m) {
  constexpr std::size_t kChunk = 64;
  const std::size_t n = m.size();
  const double* col[9] = {m.jacobian[0].data(), m.jacobian[1].data(), m.jacobian[2].data(),
                          m.jacobian[3].data(), m.jacobian[4].data(), m.jacobian[5].data(),
                          m.inside.data(),      m.value.data(),       m.outside.data()};
  const double* in = m.inside.data();
  double h[9][9] = {};
  double chunk[9][kChunk];
  for (std::size_t begin = 0; begin < n; begin += kChunk) {
    const std::size_t len = std::min(kChunk, n - begin);
    // The columns masked by `inside` (0 / 1), with the photometric ones' sign.
    for (int r = 0; r < 9; ++r) {
      const double sign = r < 6 ? 1 : -1;
      for (std::size_t k = 0; k < kChunk; ++k) chunk[r][k] = k < len ? sign * in[begin + k] * col[r][begin + k] : 0;
    }
    for (int r = 0; r < 9; ++r)
      for (int c = r; c < 9; ++c) {
        double sum[kLanes] = {};
        for (std::size_t k = 0; k < kChunk; k += kLanes)
          for (int l = 0; l < kLanes; ++l) sum[l] += chunk[r][k + l] * chunk[c][k + l];
        h[r][c] += (sum[0] + sum[1]) + (sum[2] + sum[3]);
      }
  }
  Mat9 out;
  for (int r = 0; r < 9; ++r)
    for (int c = 0; c < 9; ++c) out(r, c) = r <= c ? h[r][c] : h[c][r];
  return out;
}

// What the iterations align: the samples, and the normal matrix of the pose where their
// Jacobian was last taken.
struct Model {
  Samples samples;
  Mat9 h, h_inverse;
  State linearised;  // where
};

// How far the pose may move from where the Jacobian was taken before it is taken again.
constexpr double kLinearTurn = 0.5 * CV_PI / 180;  // rad
constexpr double kLinearShift = 0.25;              // px, at any corner

// Gauss-Newton over (rotation as a left increment, translation, bias, gain, surround)
// with the Jacobian and normal matrix of the start pose, linearised again only after a
// step that turned the tag by half a degree or moved a corner by a quarter pixel: near
// the corner pose J changes by a percent or so, the iterations converge nearly as fast,
// and each costs one pass of residuals instead of a new J and normal matrix.
class Alignment {
 public:
  // `model`'s samples as built (allocate() them first) or as a previous alignment left them.
  Alignment(const cv::Mat& gray, Model& model) : gray_(gray), model_(model), m_(model.samples) {}

  // The lens at each sample's start pixel (CameraModel' K and D).
  void linearise_lens(const State& s, const CameraModel& camera) {
    const std::size_t n = m_.size();
    const bool distorted = !camera.D.empty() && cv::countNonZero(camera.D) > 0;
    if (!distorted) {
      m_.offset_x.assign(n, camera.K(0, 2));
      m_.offset_y.assign(n, camera.K(1, 2));
      m_.lens00.assign(n, camera.K(0, 0));
      m_.lens01.assign(n, camera.K(0, 1));
      m_.lens10.assign(n, 0);
      m_.lens11.assign(n, camera.K(1, 1));
      return;
    }
    // d pixel / d translation of a point at depth 1 is d pixel / d normalised point.
    constexpr std::size_t kChunk = 256;
    std::vector<cv::Point3d> points;
    std::vector<cv::Point2d> pixels;
    cv::Mat jacobian;
    for (std::size_t begin = 0; begin < n; begin += kChunk) {
      const std::size_t end = std::min(n, begin + kChunk);
      points.clear();
      for (std::size_t k = begin; k < end; ++k) {
        const cv::Vec3d q = s.rotation * cv::Vec3d(m_.x[k], m_.y[k], 0) + s.translation;
        points.emplace_back(q[0] / q[2], q[1] / q[2], 1);
      }
      cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(camera.K), camera.D, pixels,
                        jacobian);
      for (std::size_t k = begin; k < end; ++k) {
        const int row = 2 * static_cast<int>(k - begin);
        m_.lens00[k] = jacobian.at<double>(row, 3);
        m_.lens01[k] = jacobian.at<double>(row, 4);
        m_.lens10[k] = jacobian.at<double>(row + 1, 3);
        m_.lens11[k] = jacobian.at<double>(row + 1, 4);
        const cv::Point3d& p = points[k - begin];
        m_.offset_x[k] = pixels[k - begin].x - m_.lens00[k] * p.x - m_.lens01[k] * p.y;
        m_.offset_y[k] = pixels[k - begin].y - m_.lens10[k] * p.x - m_.lens11[k] * p.y;
      }
    }
  }

  // bias, gain and surround by linear least squares at the pose of `s`, over every 8th
  // sample: they only scale the Jacobian (the iterations refine them), a percent is enough.
  void fit_photometry(State& s) {
    if (!in_front(s)) return;
    project(m_, s.rotation, s.translation);
    cv::Matx33d h = cv::Matx33d::zeros();
    cv::Vec3d b(0, 0, 0);
    for (std::size_t k = 0; k < m_.size(); k += 8) {
      double intensity;
      if (!sample_bilinear(gray_, m_.px[k], m_.py[k], intensity)) continue;
      const cv::Vec3d j(1, m_.value[k], m_.outside[k]);
      h += j * j.t();
      b += j * intensity;
    }
    cv::Vec3d x;
    if (cv::solve(h, b, x, cv::DECOMP_CHOLESKY)) s.bias = x[0], s.gain = x[1], s.surround = x[2];
  }

  // Each sample's pose Jacobian at `s`, the normal matrix over the samples inside the
  // image, and the residuals at `s` (in the same pass); false when the matrix is singular.
  bool linearise(const State& s, double scale, Residuals& out) {
    const cv::Matx33d& R = s.rotation;
    if (!in_front(s)) return false;
    project(m_, R, s.translation);
    sample(m_, gray_);
    jacobians(m_, s, scale * cv::Vec3d(R(0, 0), R(1, 0), R(2, 0)), scale * cv::Vec3d(R(0, 1), R(1, 1), R(2, 1)));
    out = accumulate(m_, s.bias, s.gain, s.surround);
    model_.h = normal_matrix(m_);
    model_.linearised = s;
    return cv::invert(model_.h, model_.h_inverse, cv::DECOMP_CHOLESKY) != 0;
  }

  Residuals residuals(const State& s) {
    if (!in_front(s)) return {};
    project(m_, s.rotation, s.translation);
    sample(m_, gray_);
    return accumulate(m_, s.bias, s.gain, s.surround);
  }

  Vec9 step(const Residuals& r) const { return -(model_.h_inverse * r.g); }

  // A step's length in standard deviations of the estimate, squared: the estimate's
  // covariance is sigma^2 H^-1, sigma^2 the residuals' mean square.
  double significance(const Vec9& d, const Residuals& r) const { return (d.t() * model_.h * d)(0) / r.cost; }

 private:
  // True when every sample is in front of the camera at `s`: depth is affine over the
  // marker plane, so the corners of the samples' bounding box decide.
  bool in_front(const State& s) const {
    for (double x : {m_.x_min, m_.x_max})
      for (double y : {m_.y_min, m_.y_max})
        if (!((s.rotation * cv::Vec3d(x, y, 0) + s.translation)[2] > 0)) return false;
    return true;
  }

  const cv::Mat& gray_;
  Model& model_;
  Samples& m_;
};

// `s` after the step f * d.
State moved(const State& s, const Vec9& d, double f) {
  cv::Matx33d rot;
  cv::Rodrigues(cv::Vec3d(f * d(0), f * d(1), f * d(2)), rot);
  return {rot * s.rotation, s.translation + f * cv::Vec3d(d(3), d(4), d(5)), s.bias + f * d(6), s.gain + f * d(7),
          s.surround + f * d(8)};
}

// How far (px) a step moves the tag's corners, to first order through a pinhole: the
// iterations stop when no corner would move measurably.
double step_shift(const State& s, const Vec9& d, const std::array<cv::Point3d, 4>& corners, double focal) {
  const cv::Vec3d w(d(0), d(1), d(2)), t(d(3), d(4), d(5));
  double worst = 0;
  for (const cv::Point3d& c : corners) {
    const cv::Vec3d rp = s.rotation * cv::Vec3d(c), q = rp + s.translation;
    const cv::Vec3d moved = w.cross(rp) + t;
    worst = std::max(worst, focal * std::hypot(moved[0], moved[1]) / q[2]);
  }
  return worst;
}

double max_corner_shift(const std::array<cv::Point2f, 4>& a, const std::array<cv::Point2f, 4>& b) {
  double worst = 0;
  for (int i = 0; i < 4; ++i) worst = std::max(worst, double(cv::norm(a[i] - b[i])));
  return worst;
}

// The samples of `tag` at the pose `start`, where its longest edge is `edge` px.
void build_samples(const MarkerTemplate& tag, double size, const CameraModel& camera, const MarkerPose& start,
                   double edge, const PoseRefineConfig& config, Samples& samples) {
  const double modules = tag.black_hi - tag.black_lo, scale = size / modules;  // metres per module
  const double mid = (tag.black_lo + tag.black_hi) / 2;
  // Pixel area and bilinear sampling add about 1/12 + 1/6 px^2 to the blur's variance.
  const double sigma = std::sqrt(config.blur * config.blur + 0.25);
  // A sample with a gradient under 10% of a black-to-white edge's peak, over 2.1 sigma
  // from it, carries 0.24% of the edge's information (erfc(2.15)): not worth its cost.
  const double min_grad = 0.10 * 255 / (std::sqrt(2 * CV_PI) * sigma);

  TemplateBlur blurred(tag.image);
  const cv::Vec3d du = scale * cv::Vec3d(start.rotation(0, 0), start.rotation(1, 0), start.rotation(2, 0));
  const cv::Vec3d dv = scale * cv::Vec3d(start.rotation(0, 1), start.rotation(1, 1), start.rotation(2, 1));
  // One sample per image pixel (step template units apart), up to the template's outer
  // edge: beyond it the tag's surroundings, of unknown grey. Module by module: the blur
  // pulled back onto the marker plane is taken at the module's centre (it changes by a
  // few percent across a module at most), so each grid column's and row's weights serve
  // the whole module.
  const double step = modules / edge, lo = step / 2;
  const int points = static_cast<int>(std::floor((tag.image.cols - lo) / step)) + 1;
  std::vector<Axis> columns, rows;
  std::vector<TemplateBlur::Corner> module_corners;
  double coeff[kMaxTerms + 1];
  for (int j = 0; j < tag.image.rows; ++j)
    for (int i = 0; i < tag.image.cols; ++i) {
      const double uc = i + 0.5, vc = j + 0.5;
      const cv::Vec3d q = start.rotation * cv::Vec3d(scale * (uc - mid), scale * (vc - mid), 0) + start.translation;
      if (q[2] <= 0) continue;
      const double iz = 1 / q[2];
      const cv::Matx23d dx_dq(camera.K(0, 0) * iz, 0, -camera.K(0, 0) * q[0] * iz * iz, 0, camera.K(1, 1) * iz,
                              -camera.K(1, 1) * q[1] * iz * iz);
      const cv::Vec2d cu = dx_dq * du, cv_ = dx_dq * dv;
      const cv::Matx22d inv = cv::Matx22d(cu[0], cv_[0], cu[1], cv_[1]).inv();
      const cv::Matx22d blur = sigma * sigma * inv * inv.t();
      const double su = std::sqrt(blur(0, 0)), sv = std::sqrt(blur(1, 1)), rho = blur(0, 1) / (su * sv);
      int terms = TemplateBlur::terms_for(rho);
      const double reach = 0.5 + 4 * std::max(su, sv) * (terms < 0 ? std::sqrt(2.0) : 1.0);
      if (flat_around(tag.image, uc, vc, reach)) continue;
      if (terms > 0) {
        blurred.corners_near(uc, vc, reach, module_corners);
        if (module_corners.empty()) terms = 0;  // straight edges only: exact without the series
        coeff[0] = 1;
        for (int k = 1; k <= terms; ++k) coeff[k] = coeff[k - 1] * rho / k;
      }
      // Template gradient -> image gradient: inv^T.
      const double g00 = inv(0, 0), g01 = inv(1, 0), g10 = inv(0, 1), g11 = inv(1, 1);
      // The grid points in this module: u = lo + k step in [i, i + 1).
      const int k0 = std::max(0, static_cast<int>(std::ceil((i - lo) / step)));
      const int k1 = std::min(points - 1, static_cast<int>(std::ceil((i + 1 - lo) / step)) - 1);
      const int l0 = std::max(0, static_cast<int>(std::ceil((j - lo) / step)));
      const int l1 = std::min(points - 1, static_cast<int>(std::ceil((j + 1 - lo) / step)) - 1);
      if (k1 < k0 || l1 < l0) continue;
      if (terms >= 0) {
        columns.resize(k1 - k0 + 1);
        rows.resize(l1 - l0 + 1);
        for (int k = k0; k <= k1; ++k) columns[k - k0].set(blurred.table(), lo + k * step, su, tag.image.cols, terms);
        for (int l = l0; l <= l1; ++l) rows[l - l0].set(blurred.table(), lo + l * step, sv, tag.image.rows, terms);
      }
      for (int l = l0; l <= l1; ++l)
        for (int k = k0; k <= k1; ++k) {
          const double u = lo + k * step, v = lo + l * step;
          // Over 2.5 sigma from every module boundary both ways: a gradient under 5 % of an
          // edge's peak per boundary, below min_grad.
          if (terms >= 0 && columns[k - k0].clearance > 2.5 && rows[l - l0].clearance > 2.5) continue;
          const Blurred b = terms >= 0 ? blurred.at(columns[k - k0], rows[l - l0], module_corners, coeff, terms)
                                       : blurred.by_quadrature(u, v, blur);
          const double gx = g00 * b.grad[0] + g01 * b.grad[1], gy = g10 * b.grad[0] + g11 * b.grad[1];
          if (gx * gx + gy * gy < min_grad * min_grad) continue;
          samples.add(scale * (u - mid), scale * (v - mid), b);
        }
    }
}

}  // namespace

// What a track keeps of a tag's last alignment.
struct RefineTrack::Memory {
  // What the model was made for: another template, size, camera or blur starts afresh.
  cv::Mat tag;
  double black_lo = 0, black_hi = 0, size = 0, blur = 0;
  cv::Matx33d K;
  cv::Mat D;
  std::array<cv::Point2f, 4> built;  // the corner pose's corners when the samples were built
  Model model;
  State end;  // where the alignment ended

  // Made for this tag, camera and pose; the samples emptied, keeping their memory.
  void start(const MarkerTemplate& t, double s, const CameraModel& camera, const PoseRefineConfig& config,
             const std::array<cv::Point2f, 4>& corners) {
    t.image.copyTo(tag);
    black_lo = t.black_lo, black_hi = t.black_hi, size = s, blur = config.blur, K = camera.K;
    camera.D.copyTo(D);
    built = corners;
    model.samples.clear();
  }

  bool made_for(const MarkerTemplate& t, double s, const CameraModel& camera, const PoseRefineConfig& config) const {
    const auto same = [](const cv::Mat& a, const cv::Mat& b) {
      return a.size() == b.size() && a.type() == b.type() && (a.empty() || cv::norm(a, b, cv::NORM_INF) == 0);
    };
    return same(tag, t.image) && black_lo == t.black_lo && black_hi == t.black_hi && size == s &&
           blur == config.blur && K == camera.K && same(D, camera.D);
  }
};

RefineTrack::RefineTrack() = default;
RefineTrack::~RefineTrack() = default;
RefineTrack::RefineTrack(RefineTrack&&) noexcept = default;
RefineTrack& RefineTrack::operator=(RefineTrack&&) noexcept = default;

const char* describe(RefineFallback why) {
  switch (why) {
    case RefineFallback::None: return "refined";
    case RefineFallback::TooSmall: return "the tag is too small (under 8 px or 64 edge samples)";
    case RefineFallback::OutOfImage: return "over a tenth of the tag's samples are outside the image";
    case RefineFallback::Degenerate: return "the alignment is degenerate (tag behind the camera or singular normal equations)";
    case RefineFallback::RanAway: return "the alignment ran away from the detected corners";
  }
  return "unknown";
}

MarkerPose refine_marker_pose(const cv::Mat& gray, const MarkerTemplate& tag, double size,
                              const CameraModel& camera, const MarkerPose& start,
                              const PoseRefineConfig& config, RefineFallback* fallback, RefineTrack* track) {
  const auto keep_start = [&](RefineFallback why) {
    if (fallback) *fallback = why;
    if (track != nullptr) {
      track->memory_.reset();
      track->resumed_ = false;
    }
    return start;
  };
  if (fallback) *fallback = RefineFallback::None;
  std::array<cv::Point2f, 4> corners = project_marker(size, start.rotation, start.translation, camera);
  double edge = 0;
  for (int i = 0; i < 4; ++i) edge = std::max(edge, double(cv::norm(corners[i] - corners[(i + 1) % 4])));
  const double modules = tag.black_hi - tag.black_lo;
  if (edge < 8) return keep_start(RefineFallback::TooSmall);
  if (modules <= 0 || tag.image.cols > kMaxModules || tag.image.rows > kMaxModules)
    return keep_start(RefineFallback::Degenerate);
  const double scale = size / modules;  // metres per module

  // A tag that has not moved starts where its last alignment ended, with the samples and
  // normal equations it ended with: its corner pose is within max_shift of the one its
  // samples were built at and of where it ended (the result it would be allowed to keep).
  RefineTrack::Memory* memory = track != nullptr ? track->memory_.get() : nullptr;
  const bool warm =
      memory != nullptr && memory->made_for(tag, size, camera, config) &&
      max_corner_shift(corners, memory->built) <= config.max_shift &&
      max_corner_shift(project_marker(size, memory->end.rotation, memory->end.translation, camera), corners) <=
          config.max_shift;
  Model own;
  if (track != nullptr && !warm) {
    if (memory == nullptr) track->memory_ = std::make_unique<RefineTrack::Memory>();
    track->memory_->start(tag, size, camera, config, corners);
  }
  if (track != nullptr) track->resumed_ = warm;
  Model& model = track != nullptr ? track->memory_->model : own;
  const std::array<cv::Point3d, 4> object = marker_object_points(size);

  State s{start.rotation, start.translation};
  Alignment align(gray, model);
  Residuals cur;
  if (warm) {
    s = memory->end;
    align.fit_photometry(s);
    // Within the bounds the iterations keep a Jacobian for (below), the track's holds.
    const State& at = model.linearised;
    cv::Vec3d turn;
    cv::Rodrigues(s.rotation * at.rotation.t(), turn);
    const bool holds = cv::norm(turn) <= kLinearTurn &&
                       max_corner_shift(project_marker(size, s.rotation, s.translation, camera),
                                        project_marker(size, at.rotation, at.translation, camera)) <= kLinearShift &&
                       std::abs(s.gain - at.gain) <= 0.05 * std::abs(at.gain);
    if (holds)
      cur = align.residuals(s);
    else if (!align.linearise(s, scale, cur))
      return keep_start(RefineFallback::Degenerate);
  } else {
    build_samples(tag, size, camera, start, edge, config, model.samples);
    if (model.samples.size() < 64) return keep_start(RefineFallback::TooSmall);
    model.samples.allocate();
    align.linearise_lens(s, camera);
    align.fit_photometry(s);
    if (!align.linearise(s, scale, cur)) return keep_start(RefineFallback::Degenerate);
  }
  const int needed = static_cast<int>(model.samples.size() * 0.9);
  if (cur.count < needed) return keep_start(RefineFallback::OutOfImage);  // cut by the image border
  for (int it = 0; it < config.max_iterations; ++it) {
    const Vec9 delta = align.step(cur);
    const double sd2 = align.significance(delta, cur);
    // Converged: a step under a tenth of the estimate's standard deviation changes nothing
    // that matters, and is taken without the pass that would check it. (A pixel measure
    // would not do: near head-on, degrees of tilt move the corners by hundredths.)
    if (sd2 < 0.01) {
      s = moved(s, delta, 1);
      break;
    }
    double taken = 0;
    for (double f = 1; f >= 0.125; f /= 2) {
      const State next = moved(s, delta, f);
      const Residuals n = align.residuals(next);
      if (n.count >= needed && n.cost <= cur.cost) {
        s = next;
        cur = n;
        taken = f;
        break;
      }
      // Under half a standard deviation and still no lower cost: the cost's noise floor
      // (bilinear sampling), nothing better to find along it.
      if (f * f * sd2 < 0.25) break;
    }
    if (taken == 0) break;
    // After a turn of half a degree or a quarter pixel of motion the start's Jacobian no
    // longer holds.
    const double turn = taken * std::sqrt(delta(0) * delta(0) + delta(1) * delta(1) + delta(2) * delta(2));
    if ((turn > kLinearTurn || taken * step_shift(s, delta, object, camera.K(0, 0)) > kLinearShift) &&
        !align.linearise(s, scale, cur))
      break;
  }

  MarkerPose out = start;
  out.rotation = s.rotation;
  out.translation = s.translation;
  if (max_corner_shift(project_marker(size, s.rotation, s.translation, camera), corners) > config.max_shift)
    return keep_start(RefineFallback::RanAway);
  if (track != nullptr) track->memory_->end = s;
  return out;
}

}  // namespace mxr::marker
