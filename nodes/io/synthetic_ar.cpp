#include "nodes/io/synthetic_ar.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>

#include "nodes/io/synthetic_stereo.hpp"
#include "nodes/marker/apriltag_detector.hpp"

namespace mxr {

namespace {

constexpr double kDeg = std::numbers::pi / 180;

cv::Matx33d rot_x(double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  return {1, 0, 0, 0, c, -s, 0, s, c};
}

// Colours (BGR, 0..255) and light. The table is a warm beige (OpenCV hue 16, saturation
// ~80), the skin a more saturated orange-pink (hue 10, saturation ~140): a skin
// classifier in HSV tells them apart, but not the table in shadow, which is a little more
// saturated (light bounced off the table) and half as bright.
const cv::Vec3d kTable(120, 150, 175), kSkin(100, 140, 220);
constexpr double kAmbient = 0.45, kShadowLevel = 0.5, kShadowChroma = 0.35;

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// A point (x, y) = a + s (b - a), s in 0..1, of the hand's path, keyframed in the marker
// frame (m); the hand moves between keys with smoothstep easing.
struct Key {
  int frame;
  cv::Vec3d position;
};

// 300 frames at 30 Hz: 15 without the hand (for background learning), in from the right,
// a quick tap down onto the right arrow at (0.09, 0, -0.02), held there, up and across
// between the camera and the tag (hiding it), a tap onto the left arrow, held, up and out
// to the left, and back to the start behind the camera (out of view). The taps go down
// and up in 4 frames, so a touch starts and ends within a frame.
const std::vector<Key> kPath = {
    {0, {0.55, 0.10, -0.16}},    {15, {0.55, 0.10, -0.16}},   {45, {0.20, 0.02, -0.15}},
    {58, {0.09, 0.0, -0.15}},    {62, {0.09, 0.0, -0.04}},    {100, {0.09, 0.0, -0.04}},
    {104, {0.09, 0.0, -0.15}},   {120, {0.03, 0.16, -0.14}},  {135, {-0.03, 0.16, -0.14}},
    {153, {-0.09, 0.0, -0.15}},  {157, {-0.09, 0.0, -0.04}},  {195, {-0.09, 0.0, -0.04}},
    {199, {-0.09, 0.0, -0.15}},  {240, {-0.55, 0.12, -0.16}}, {255, {-0.4, 0.75, -0.45}},
    {285, {0.4, 0.75, -0.45}},   {300, {0.55, 0.10, -0.16}}};

cv::Vec3d path_position(double f) {
  for (std::size_t i = 1; i < kPath.size(); ++i)
    if (f <= kPath[i].frame) {
      const Key& a = kPath[i - 1];
      const Key& b = kPath[i];
      const double s = smoothstep(0, 1, (f - a.frame) / (b.frame - a.frame));
      return a.position + s * (b.position - a.position);
    }
  return kPath.back().position;
}

// Sphere through up to four points on its boundary (the smallest one through 2 or 3).
struct Ball {
  cv::Vec3d c{0, 0, 0};
  double r2 = -1;  // squared radius; < 0: empty
  bool holds(const cv::Vec3d& p) const { return r2 >= 0 && cv::norm(p - c, cv::NORM_L2SQR) <= r2 * (1 + 1e-9) + 1e-15; }
};

Ball ball_of(const std::vector<cv::Vec3d>& b) {
  Ball s;
  if (b.empty()) return s;
  if (b.size() == 1) return {b[0], 0};
  if (b.size() == 2) return {(b[0] + b[1]) * 0.5, cv::norm(b[1] - b[0], cv::NORM_L2SQR) / 4};
  const cv::Vec3d a = b[1] - b[0], c = b[2] - b[0];
  if (b.size() == 3) {
    // Circumcentre in the plane of the three points.
    const cv::Vec3d n = a.cross(c);
    const double nn = n.dot(n);
    if (nn < 1e-30) return ball_of({b[0], cv::norm(a) > cv::norm(c) ? b[1] : b[2]});
    const cv::Vec3d o = (c.dot(c) * n.cross(a) + a.dot(a) * c.cross(n)) / (2 * nn);
    return {b[0] + o, o.dot(o)};
  }
  const cv::Vec3d d = b[3] - b[0];
  const cv::Matx33d M(a[0], a[1], a[2], c[0], c[1], c[2], d[0], d[1], d[2]);
  const double det = cv::determinant(M);
  if (std::abs(det) < 1e-30) return ball_of({b[0], b[1], b[2]});
  const cv::Vec3d o = M.inv() * cv::Vec3d(a.dot(a), c.dot(c), d.dot(d)) * 0.5;
  return {b[0] + o, o.dot(o)};
}

Ball welzl(std::vector<cv::Vec3d>& p, std::size_t n, std::vector<cv::Vec3d>& boundary) {
  Ball s = ball_of(boundary);
  if (boundary.size() == 4) return s;
  for (std::size_t i = 0; i < n; ++i) {
    if (s.holds(p[i])) continue;
    boundary.push_back(p[i]);
    s = welzl(p, i, boundary);
    boundary.pop_back();
    // Move to front: points that defined a sphere are tried first next time.
    std::rotate(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(i), p.begin() + static_cast<std::ptrdiff_t>(i) + 1);
  }
  return s;
}

}  // namespace

// Smooth value noise on an n^3 grid of `cell` metres, trilinear, wrapping; values -1..1.
class SyntheticArRenderer::SkinTexture {
 public:
  SkinTexture(int n, double cell, unsigned seed) : n_(n), cell_(cell), v_(static_cast<std::size_t>(n) * n * n) {
    cv::RNG rng(seed);
    for (float& x : v_) x = static_cast<float>(rng.uniform(-1.0, 1.0));
  }
  double at(const cv::Vec3d& p) const {
    double g[3];
    int i[3];
    for (int k = 0; k < 3; ++k) {
      const double q = p[k] / cell_ + n_ / 2.0;
      i[k] = static_cast<int>(std::floor(q));
      g[k] = q - i[k];
    }
    double sum = 0;
    for (int c = 0; c < 8; ++c) {
      const int x = wrap(i[0] + (c & 1)), y = wrap(i[1] + ((c >> 1) & 1)), z = wrap(i[2] + ((c >> 2) & 1));
      const double w = ((c & 1) ? g[0] : 1 - g[0]) * (((c >> 1) & 1) ? g[1] : 1 - g[1]) *
                       (((c >> 2) & 1) ? g[2] : 1 - g[2]);
      sum += w * v_[(static_cast<std::size_t>(z) * n_ + y) * n_ + x];
    }
    return sum;
  }

 private:
  int wrap(int i) const { return ((i % n_) + n_) % n_; }
  int n_;
  double cell_;
  std::vector<float> v_;
};

HandModel synthetic_hand() {
  // A closed right hand, about 9 x 11 x 5 cm: the palm, four fingers curled in front of
  // it (knuckles up), the thumb tucked across them.
  HandModel h;
  h.parts.push_back({{0, -0.006, 0}, cv::Matx33d::eye(), {0.040, 0.044, 0.021}});
  const double xs[] = {-0.027, -0.009, 0.009, 0.026};
  const double lengths[] = {0.017, 0.020, 0.021, 0.019};
  for (int k = 0; k < 4; ++k)
    h.parts.push_back({{xs[k], 0.040, -0.002}, rot_x(-70), {0.0088, lengths[k], 0.0125}});
  const cv::Matx33d thumb = cv::Matx33d(std::cos(60 * kDeg), -std::sin(60 * kDeg), 0, std::sin(60 * kDeg),
                                        std::cos(60 * kDeg), 0, 0, 0, 1);
  h.parts.push_back({{0.016, 0.030, 0.012}, thumb, {0.011, 0.026, 0.011}});

  std::vector<cv::Vec3d> surface;
  constexpr int kRings = 24, kSegments = 48;
  for (const Ellipsoid& e : h.parts)
    for (int i = 0; i <= kRings; ++i)
      for (int j = 0; j < kSegments; ++j) {
        const double th = std::numbers::pi * i / kRings, ph = 2 * std::numbers::pi * j / kSegments;
        const cv::Vec3d u(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        surface.push_back(e.centre + e.rotation * cv::Vec3d(u[0] * e.semi_axes[0], u[1] * e.semi_axes[1],
                                                            u[2] * e.semi_axes[2]));
      }
  enclosing_sphere(std::move(surface), h.centre, h.radius);
  return h;
}

void enclosing_sphere(std::vector<cv::Vec3d> points, cv::Vec3d& centre, double& radius) {
  std::vector<cv::Vec3d> boundary;
  const Ball b = welzl(points, points.size(), boundary);
  centre = b.c;
  radius = std::sqrt(std::max(b.r2, 0.0));
}

HandPose synthetic_hand_pose(const SyntheticArOptions& o, std::int64_t n) {
  const double f = static_cast<double>(n % o.frames_per_cycle) * 300.0 / o.frames_per_cycle;
  HandPose pose;
  // Palm down, fingers pointing away from the camera (marker -y), back of the hand up
  // (marker -z); a slight turn about the vertical as it moves.
  const double yaw = 12 * std::sin(2 * std::numbers::pi * f / 300) * kDeg;
  const cv::Matx33d base(1, 0, 0, 0, -1, 0, 0, 0, -1);
  const cv::Matx33d turn(std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1);
  pose.rotation = turn * base;
  pose.position = path_position(f);
  return pose;
}

struct SyntheticArRenderer::View {
  cv::Vec3d origin;         // camera centre, marker frame
  cv::Mat sharp, blurred;   // the table and tag without the hand, CV_8UC3
  cv::Mat disparity;        // their true disparity, CV_32FC1 (left view)
};

SyntheticArRenderer::SyntheticArRenderer(const SyntheticArOptions& o)
    : options_(o), hand_(synthetic_hand()), skin_(std::make_unique<SkinTexture>(48, 0.003, o.seed + 1)) {
  const double f = o.focal, cx = (o.size.width - 1) / 2.0, cy = (o.size.height - 1) / 2.0;
  rig_ = ideal_rig(o.size, f, o.baseline);

  // The camera looks down at `tilt` onto the tag's centre: its rows (x, y, z axes) in
  // the marker frame, where the table is z = 0 and up is -z.
  const double t = o.tilt_deg * kDeg;
  const cv::Vec3d x_axis(1, 0, 0), z_axis(0, -std::cos(t), std::sin(t));
  const cv::Vec3d y_axis = z_axis.cross(x_axis);
  R_ = cv::Matx33d(x_axis[0], x_axis[1], x_axis[2], y_axis[0], y_axis[1], y_axis[2], z_axis[0],
                   z_axis[1], z_axis[2]);
  const double range = o.camera_height / std::sin(t);
  const cv::Vec3d left = -range * z_axis;
  light_ = cv::normalize(cv::Vec3d(-0.35, 0.45, -1.0));

  tag_.id = o.tag_id;
  tag_.family = "tag36h11";
  tag_.has_pose = true;
  tag_.rotation = R_;
  tag_.translation = -(R_ * left);
  const double h = o.tag_size / 2;
  const cv::Vec3d corners[4] = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  auto project = [&](const cv::Vec3d& m) {
    const cv::Vec3d c = R_ * (m - left);
    return cv::Point2d(f * c[0] / c[2] + cx, f * c[1] / c[2] + cy);
  };
  for (int i = 0; i < 4; ++i) tag_.corners[i] = cv::Point2f(project(corners[i]));
  tag_.centre = cv::Point2f(project({0, 0, 0}));

  // The tag's own image (one module per pixel, white border included) on a sheet of
  // paper one module wider all round.
  double lo = 0, hi = 0;
  const cv::Mat tag_image = marker::apriltag_image("tag36h11", o.tag_id, &lo, &hi);
  const double module = o.tag_size / (hi - lo), paper = (tag_image.cols / 2.0 + 1) * module;
  const cv::Vec3d outer[4] = {{-paper, -paper, 0}, {paper, -paper, 0}, {paper, paper, 0}, {-paper, paper, 0}};
  std::vector<cv::Point> quad;
  tag_in_view_ = true;
  for (const cv::Vec3d& corner : outer) {
    const cv::Point2d q = project(corner);
    tag_in_view_ = tag_in_view_ && q.x >= 0 && q.y >= 0 && q.x <= o.size.width - 1 && q.y <= o.size.height - 1;
    quad.emplace_back(cvRound(q.x), cvRound(q.y));
  }
  tag_box_ = cv::boundingRect(quad) & cv::Rect({0, 0}, o.size);
  cv::Mat quad_mask = cv::Mat::zeros(o.size, CV_8UC1);
  cv::fillConvexPoly(quad_mask, quad, cv::Scalar(255));
  tag_quad_ = quad_mask(tag_box_).clone();

  // Table texture: brightness over 1.2 m x 1.2 m at 1.5 mm, three scales of noise and
  // a faint grain, so block matching finds texture everywhere.
  cv::RNG rng(o.seed);
  constexpr int kTexels = 800;
  cv::Mat fine(kTexels, kTexels, CV_32F);
  rng.fill(fine, cv::RNG::UNIFORM, -1.0, 1.0);
  // Blurred with wrap-around, so the tiles meet without a seam.
  const auto periodic_blur = [&](double sigma) {
    const int pad = static_cast<int>(std::ceil(4 * sigma));
    cv::Mat padded, blurred;
    cv::copyMakeBorder(fine, padded, pad, pad, pad, pad, cv::BORDER_WRAP);
    cv::GaussianBlur(padded, blurred, cv::Size(0, 0), sigma);
    return cv::Mat(blurred(cv::Rect(pad, pad, kTexels, kTexels)).clone());
  };
  cv::Mat mid = periodic_blur(4), coarse = periodic_blur(16);
  cv::normalize(mid, mid, -1, 1, cv::NORM_MINMAX);
  cv::normalize(coarse, coarse, -1, 1, cv::NORM_MINMAX);
  table_texture_ = 1.0 + 0.10 * fine + 0.12 * mid + 0.10 * coarse;
  for (int y = 0; y < kTexels; ++y) {
    float* row = table_texture_.ptr<float>(y);
    for (int x = 0; x < kTexels; ++x)
      row[x] *= static_cast<float>(1 + 0.05 * std::sin(2 * std::numbers::pi * (x / 37.0 + 2 * coarse.at<float>(y, x))));
  }

  views_.resize(2);
  views_[0].origin = left;
  views_[1].origin = left + o.baseline * x_axis;  // the right camera, `baseline` to the right
  for (View& v : views_) draw_static(v, tag_image, lo, hi);

  // Sensor noise: a bank bigger than a frame, read at an offset that changes every frame.
  // Kept as its positive and negative parts, so adding it is two saturating 8-bit passes.
  cv::Mat noise(o.size.height + 64, o.size.width + 64, CV_16SC3);
  rng.fill(noise, cv::RNG::NORMAL, 0, o.noise);
  cv::max(noise, 0, noise_up_);
  cv::max(-noise, 0, noise_down_);
  noise_up_.convertTo(noise_up_, CV_8U);
  noise_down_.convertTo(noise_down_, CV_8U);
}

SyntheticArRenderer::~SyntheticArRenderer() = default;

void SyntheticArRenderer::draw_static(View& v, const cv::Mat& tag_image, double tag_lo, double tag_hi) {
  const SyntheticArOptions& o = options_;
  const double f = o.focal, cx = (o.size.width - 1) / 2.0, cy = (o.size.height - 1) / 2.0;
  const cv::Matx33d Rt = R_.t();
  // The black square spans +-tag_size / 2 of the marker frame; the tag image (its white
  // border included) spans +-cols / 2 modules, and the paper one module more.
  const double module = o.tag_size / (tag_hi - tag_lo);
  const double half_image = tag_image.cols / 2.0 * module, half_paper = half_image + module;
  const double lit = kAmbient + (1 - kAmbient) * -light_[2];  // the table faces up (-z)
  v.sharp.create(o.size, CV_8UC3);
  v.disparity.create(o.size, CV_32F);
  constexpr int kSamples = 3;  // per pixel and axis: the tag's edges come out antialiased
  for (int y = 0; y < o.size.height; ++y) {
    cv::Vec3b* out = v.sharp.ptr<cv::Vec3b>(y);
    float* disp = v.disparity.ptr<float>(y);
    for (int x = 0; x < o.size.width; ++x) {
      cv::Vec3d sum(0, 0, 0);
      for (int sy = 0; sy < kSamples; ++sy)
        for (int sx = 0; sx < kSamples; ++sx) {
          const double u = x + (sx - 1) / 3.0, w = y + (sy - 1) / 3.0;
          const cv::Vec3d d = Rt * cv::Vec3d((u - cx) / f, (w - cy) / f, 1);
          const cv::Vec3d p = v.origin + (-v.origin[2] / d[2]) * d;  // on the table, z = 0
          if (std::abs(p[0]) < half_paper && std::abs(p[1]) < half_paper) {
            double value = 245;  // paper, and the tag's white modules
            if (std::abs(p[0]) < half_image && std::abs(p[1]) < half_image) {
              const int mx = std::min(static_cast<int>((p[0] + half_image) / module), tag_image.cols - 1);
              const int my = std::min(static_cast<int>((p[1] + half_image) / module), tag_image.rows - 1);
              if (tag_image.at<std::uint8_t>(my, mx) < 128) value = 22;
            }
            sum += cv::Vec3d(value, value, value) * lit;
          } else {
            const int n = table_texture_.cols;
            const int tx = ((static_cast<int>(std::floor(p[0] / 0.0015)) % n) + n) % n;
            const int ty = ((static_cast<int>(std::floor(p[1] / 0.0015)) % n) + n) % n;
            sum += kTable * (table_texture_.at<float>(ty, tx) * lit);
          }
        }
      sum /= kSamples * kSamples;
      out[x] = cv::Vec3b(cv::saturate_cast<std::uint8_t>(sum[0]), cv::saturate_cast<std::uint8_t>(sum[1]),
                         cv::saturate_cast<std::uint8_t>(sum[2]));
      // Depth at the pixel centre: along a ray whose camera z is 1, the parameter is Z.
      const cv::Vec3d d = Rt * cv::Vec3d((x - cx) / f, (y - cy) / f, 1);
      disp[x] = static_cast<float>(f * o.baseline * d[2] / -v.origin[2]);
    }
  }
  if (o.blur > 0)
    cv::GaussianBlur(v.sharp, v.blurred, cv::Size(0, 0), o.blur, o.blur, cv::BORDER_REFLECT);
  else
    v.blurred = v.sharp.clone();
}

namespace {

// An ellipsoid placed in the marker frame: |A (X - centre)| = 1 on its surface; N = A^T A
// turns X - centre into its (unnormalised) outward normal.
struct Placed {
  cv::Vec3d centre;
  cv::Matx33d A, N;
};

std::vector<Placed> place(const HandModel& hand, const HandPose& pose) {
  std::vector<Placed> out;
  for (const Ellipsoid& e : hand.parts) {
    const cv::Matx33d R = pose.rotation * e.rotation;
    const cv::Matx33d inv_axes(1 / e.semi_axes[0], 0, 0, 0, 1 / e.semi_axes[1], 0, 0, 0, 1 / e.semi_axes[2]);
    const cv::Matx33d A = inv_axes * R.t();
    out.push_back({pose.rotation * e.centre + pose.position, A, A.t() * A});
  }
  return out;
}

// The hand's shadow on the table: occlusion 0..1 on a grid of 2 mm texels over the
// square `area` (marker frame x, y), soft at the edges (an area light's penumbra).
constexpr double kShadowTexel = 0.002;

cv::Mat shadow_map(const std::vector<Placed>& parts, const cv::Vec3d& light, const cv::Rect2d& area) {
  const int w = static_cast<int>(std::ceil(area.width / kShadowTexel)),
            h = static_cast<int>(std::ceil(area.height / kShadowTexel));
  cv::Mat map(h, w, CV_32F);
  // Per part, in its unit-sphere space: the light direction l, |l|^2, and the table point
  // of texel (x, y) as p0 + x px + y py.
  struct Part {
    cv::Vec3d l, p0, px, py;
    double ll;
  };
  std::vector<Part> ps;
  for (const Placed& p : parts) {
    const cv::Vec3d l = p.A * light;
    const cv::Vec3d origin(area.x + 0.5 * kShadowTexel, area.y + 0.5 * kShadowTexel, 0);
    ps.push_back({l, p.A * (origin - p.centre), p.A * cv::Vec3d(kShadowTexel, 0, 0),
                  p.A * cv::Vec3d(0, kShadowTexel, 0), l.dot(l)});
  }
  for (int y = 0; y < h; ++y) {
    float* row = map.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      double occlusion = 0;
      for (const Part& k : ps) {
        // The ray from the table point towards the light: how close it passes to the
        // centre (< 1: it goes through the ellipsoid).
        const double p0 = k.p0[0] + x * k.px[0] + y * k.py[0], p1 = k.p0[1] + x * k.px[1] + y * k.py[1],
                     p2 = k.p0[2] + x * k.px[2] + y * k.py[2];
        const double pl = p0 * k.l[0] + p1 * k.l[1] + p2 * k.l[2];
        if (pl >= 0) continue;  // the ellipsoid is not between the point and the light
        const double d2 = p0 * p0 + p1 * p1 + p2 * p2 - pl * pl / k.ll;
        if (d2 < 1.69) occlusion = std::max(occlusion, 1 - smoothstep(0.7, 1.3, std::sqrt(std::max(d2, 0.0))));
      }
      row[x] = static_cast<float>(occlusion);
    }
  }
  cv::GaussianBlur(map, map, cv::Size(0, 0), 2.0);
  return map;
}

}  // namespace

void SyntheticArRenderer::render(std::int64_t n, SyntheticArFrame& frame, SyntheticArParts drawn) const {
  const SyntheticArOptions& o = options_;
  const double f = o.focal, cx = (o.size.width - 1) / 2.0, cy = (o.size.height - 1) / 2.0;
  const HandPose pose = synthetic_hand_pose(o, n);
  const std::vector<Placed> parts = place(hand_, pose);
  const cv::Vec3d sphere = pose.rotation * hand_.centre + pose.position;
  const double r = hand_.radius;

  // The shadow falls where the sphere's centre projects along the light onto the table.
  const cv::Vec3d on_table = sphere - (sphere[2] / light_[2]) * light_;
  const double reach = 1.3 * r / std::abs(light_[2]) + 0.01;
  const cv::Rect2d area(on_table[0] - reach, on_table[1] - reach, 2 * reach, 2 * reach);
  const cv::Mat shadow = shadow_map(parts, light_, area);

  frame.left.create(o.size, CV_8UC3);
  if (drawn.right) frame.right.create(o.size, CV_8UC3);
  if (drawn.truth) {
    frame.disparity.create(o.size, CV_32F);
    frame.hand_mask.create(o.size, CV_8UC1);
    views_[0].disparity.copyTo(frame.disparity);
    frame.hand_mask.setTo(0);
  }
  const int views = drawn.right ? 2 : 1;
  const int margin = o.blur > 0 ? static_cast<int>(std::ceil(3 * o.blur)) : 0;
  const cv::Rect whole({0, 0}, o.size);
  bool tag_shadowed = false;  // some of the tag's paper lies in the hand's shadow (left view)

  for (int i = 0; i < views; ++i) {
    const View& v = views_[static_cast<std::size_t>(i)];
    cv::Mat& image = i == 0 ? frame.left : frame.right;
    v.blurred.copyTo(image);
    auto project = [&](const cv::Vec3d& m) {
      const cv::Vec3d c = R_ * (m - v.origin);
      return cv::Point2d(f * c[0] / c[2] + cx, f * c[1] / c[2] + cy);
    };
    // What changes this frame: the hand's sphere and the shadow's square, as projected.
    const cv::Vec3d c = R_ * (sphere - v.origin);
    cv::Rect hand_box;
    if (c[2] - r > 0.05) {  // else it is behind the camera, or too near to be drawn
      const double half = f * r / (c[2] - r) + 1;
      const cv::Point2d at = project(sphere);
      hand_box = cv::Rect(cv::Point(static_cast<int>(std::floor(at.x - half)), static_cast<int>(std::floor(at.y - half))),
                          cv::Point(static_cast<int>(std::ceil(at.x + half)) + 1, static_cast<int>(std::ceil(at.y + half)) + 1)) & whole;
    }
    std::vector<cv::Point2f> square;
    for (const cv::Point2d& q : {cv::Point2d(area.x, area.y), cv::Point2d(area.x + area.width, area.y),
                                 cv::Point2d(area.x, area.y + area.height), cv::Point2d(area.x + area.width, area.y + area.height)})
      square.push_back(cv::Point2f(project({q.x, q.y, 0})));
    const cv::Rect shadow_box = (cv::boundingRect(square) + cv::Size(2, 2) - cv::Point(1, 1)) & whole;
    const cv::Rect content = hand_box | shadow_box;
    if (content.area() == 0) continue;
    const cv::Rect inner = (content - cv::Point(margin, margin) + cv::Size(2 * margin, 2 * margin)) & whole;
    const cv::Rect outer = (inner - cv::Point(margin, margin) + cv::Size(2 * margin, 2 * margin)) & whole;
    cv::Mat& work = work_[static_cast<std::size_t>(i)];
    v.sharp(outer).copyTo(work);
    // Pixel (x, y)'s ray in the marker frame: d = d0 + x dx + y dy (its camera z is 1).
    const cv::Matx33d Rt = R_.t();
    const cv::Vec3d d0 = Rt * cv::Vec3d(-cx / f, -cy / f, 1), dx = Rt * cv::Vec3d(1 / f, 0, 0),
                    dy = Rt * cv::Vec3d(0, 1 / f, 0);

    // The shadow: darker and more saturated table, by the occlusion at the table point.
    for (int y = shadow_box.y; y < shadow_box.y + shadow_box.height; ++y) {
      cv::Vec3b* row = work.ptr<cv::Vec3b>(y - outer.y);
      for (int x = shadow_box.x; x < shadow_box.x + shadow_box.width; ++x) {
        const double d_0 = d0[0] + x * dx[0] + y * dy[0], d_1 = d0[1] + x * dx[1] + y * dy[1],
                     d_2 = d0[2] + x * dx[2] + y * dy[2];
        const double s_t = -v.origin[2] / d_2;  // where the ray meets the table
        const double gx = (v.origin[0] + s_t * d_0 - area.x) / kShadowTexel - 0.5,
                     gy = (v.origin[1] + s_t * d_1 - area.y) / kShadowTexel - 0.5;
        if (gx < 0 || gy < 0 || gx >= shadow.cols - 1 || gy >= shadow.rows - 1) continue;
        const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
        const double ax = gx - ix, ay = gy - iy;
        const double occ = (1 - ay) * ((1 - ax) * shadow.at<float>(iy, ix) + ax * shadow.at<float>(iy, ix + 1)) +
                           ay * ((1 - ax) * shadow.at<float>(iy + 1, ix) + ax * shadow.at<float>(iy + 1, ix + 1));
        if (occ < 1e-3) continue;
        if (i == 0 && drawn.truth && tag_box_.contains({x, y}) && tag_quad_.at<std::uint8_t>(y - tag_box_.y, x - tag_box_.x))
          tag_shadowed = true;
        cv::Vec3b& px = row[x - outer.x];
        const double grey = (px[0] + px[1] + px[2]) / 3.0;
        const double chroma = 1 + kShadowChroma * occ, dim = 1 - (1 - kShadowLevel) * occ;
        for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<std::uint8_t>((grey + (px[k] - grey) * chroma) * dim);
      }
    }

    // The hand: the nearest ellipsoid along each pixel's ray, Lambert-lit, its skin
    // texture fixed to the hand.
    // Per part, in its unit-sphere space: the camera centre p0 and the ray q0 + x qx + y qy.
    struct Ray {
      cv::Vec3d p0, q0, qx, qy;
      double pp;
    };
    std::vector<Ray> rays;
    for (const Placed& p : parts) {
      const cv::Vec3d p0 = p.A * (v.origin - p.centre);
      rays.push_back({p0, p.A * d0, p.A * dx, p.A * dy, p0.dot(p0) - 1});
    }
    for (int y = hand_box.y; y < hand_box.y + hand_box.height; ++y) {
      cv::Vec3b* row = work.ptr<cv::Vec3b>(y - outer.y);
      for (int x = hand_box.x; x < hand_box.x + hand_box.width; ++x) {
        double best = 1e30;
        int hit = -1;
        for (std::size_t k = 0; k < rays.size(); ++k) {
          const Ray& r_k = rays[k];
          const double q0 = r_k.q0[0] + x * r_k.qx[0] + y * r_k.qy[0], q1 = r_k.q0[1] + x * r_k.qx[1] + y * r_k.qy[1],
                       q2 = r_k.q0[2] + x * r_k.qx[2] + y * r_k.qy[2];
          const double qq = q0 * q0 + q1 * q1 + q2 * q2, pq = r_k.p0[0] * q0 + r_k.p0[1] * q1 + r_k.p0[2] * q2;
          const double disc = pq * pq - qq * r_k.pp;
          if (disc < 0) continue;
          const double t = (-pq - std::sqrt(disc)) / qq;
          if (t > 0 && t < best) best = t, hit = static_cast<int>(k);
        }
        if (hit < 0) continue;
        const cv::Vec3d d = d0 + x * dx + y * dy;
        const cv::Vec3d point = v.origin + best * d;
        const cv::Vec3d normal = cv::normalize(parts[static_cast<std::size_t>(hit)].N * (point - parts[static_cast<std::size_t>(hit)].centre));
        const double shade = kAmbient + (1 - kAmbient) * std::max(0.0, normal.dot(light_));
        const double texture = 1 + 0.09 * skin_->at(pose.rotation.t() * (point - pose.position));
        const cv::Vec3d colour = kSkin * (shade * texture);
        row[x - outer.x] = cv::Vec3b(cv::saturate_cast<std::uint8_t>(colour[0]), cv::saturate_cast<std::uint8_t>(colour[1]),
                                     cv::saturate_cast<std::uint8_t>(colour[2]));
        if (i == 0 && drawn.truth) {
          frame.disparity.at<float>(y, x) = static_cast<float>(f * o.baseline / best);
          frame.hand_mask.at<std::uint8_t>(y, x) = 255;
        }
      }
    }

    // The lens blur over what changed; outside it the blurred table is already right.
    const cv::Rect inside = inner - outer.tl();
    if (o.blur > 0) {
      cv::GaussianBlur(work, blurred_[static_cast<std::size_t>(i)], cv::Size(0, 0), o.blur, o.blur, cv::BORDER_REFLECT);
      blurred_[static_cast<std::size_t>(i)](inside).copyTo(image(inner));
    } else {
      work(inside).copyTo(image(inner));
    }
  }

  // Sensor noise, from the bank at an offset that depends on the frame and the view.
  for (int i = 0; i < views; ++i) {
    cv::Mat& image = i == 0 ? frame.left : frame.right;
    const std::uint64_t h = (static_cast<std::uint64_t>(n) * 2 + static_cast<std::uint64_t>(i) + 1) * 0x9E3779B97F4A7C15ull;
    const int ox = static_cast<int>((h >> 20) % 64), oy = static_cast<int>((h >> 40) % 64);
    const cv::Rect at({ox, oy}, o.size);
    cv::add(image, noise_up_(at), image);  // saturating 8-bit adds, SIMD in OpenCV
    cv::subtract(image, noise_down_(at), image);
  }

  frame.hand.centre = cv::Point3d(R_ * (sphere - views_[0].origin));
  frame.hand.radius = r;
  frame.hand.blob = 0;
  frame.hand_seen = drawn.truth && cv::countNonZero(frame.hand_mask) > 0;
  frame.tag_seen = drawn.truth && tag_in_view_ && !tag_shadowed &&
                   cv::countNonZero(frame.hand_mask(tag_box_) & tag_quad_) == 0;
}

}  // namespace mxr
