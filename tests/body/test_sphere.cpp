#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "nodes/body/bounding.hpp"
#include "nodes/body/sphere.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/node_runner.hpp"

namespace {

mxr::Registry body_registry() {
  mxr::Registry r;
  mxr::register_vision_types(r.port_types());
  mxr::register_body_nodes(r);
  return r;
}

constexpr double kF = 500, kCx = 320, kCy = 240, kB = 0.1;

// A rectified rig: both cameras K = [f 0 cx; 0 f cy], the right one kB metres to the right.
mxr::Rig make_rig() {
  mxr::Rig rig;
  rig.image_size = {640, 480};
  rig.P1 = (cv::Mat_<double>(3, 4) << kF, 0, kCx, 0, 0, kF, kCy, 0, 0, 0, 1, 0);
  rig.P2 = (cv::Mat_<double>(3, 4) << kF, 0, kCx, -kF * kB, 0, kF, kCy, 0, 0, 0, 1, 0);
  return rig;
}

// A solid sphere seen through the rig: its silhouette as a mask, and a disparity map of
// its front surface (f B / Z at each pixel's ray) on the silhouette, NaN elsewhere.
struct SphereView {
  cv::Point3d centre;
  double radius;
  cv::Point2d pixel;
  cv::Mat mask, disparity;
  SphereView(cv::Point3d c, double r) : centre(c), radius(r) {
    pixel = {kF * c.x / c.z + kCx, kF * c.y / c.z + kCy};
    mask = cv::Mat::zeros(480, 640, CV_8UC1);
    disparity = cv::Mat(480, 640, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
    const cv::Vec3d cc(c.x, c.y, c.z);
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) {
        const cv::Vec3d d((x - kCx) / kF, (y - kCy) / kF, 1);
        const double dc = d.dot(cc), disc = dc * dc - d.dot(d) * (cc.dot(cc) - r * r);
        if (disc < 0) continue;
        const double z = (dc - std::sqrt(disc)) / d.dot(d);  // d's z is 1: t is Z
        mask.at<std::uint8_t>(y, x) = 255;
        disparity.at<float>(y, x) = static_cast<float>(kF * kB / z);
      }
  }
};

}  // namespace

TEST_CASE("bounding sphere: a sphere through a known rig is recovered") {
  const SphereView view({0.1, -0.05, 1.0}, 0.05);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});
  REQUIRE(blobs.size() == 1);
  std::vector<float> scratch;
  mxr::Spheres3d spheres;
  mxr::SphereOptions o;
  o.behind = mxr::behind_surface(o.sample);
  mxr::bounding_spheres(blobs, view.disparity, mxr::rectified_left_camera(make_rig()), kB, o, scratch,
                        spheres);
  REQUIRE(spheres.size() == 1);
  const mxr::Sphere3d& s = spheres[0];
  CHECK(s.blob == 0);
  CHECK(s.centre.z == doctest::Approx(view.centre.z).epsilon(0.01));
  // The centre projects back within a pixel of the true centre's projection.
  CHECK(std::abs(kF * s.centre.x / s.centre.z + kCx - view.pixel.x) <= 1.0);
  CHECK(std::abs(kF * s.centre.y / s.centre.z + kCy - view.pixel.y) <= 1.0);
  // The radius: the silhouette's half-width at that depth (one pixel of rasterisation).
  CHECK(s.radius == doctest::Approx(view.radius).epsilon(0.03));
}

TEST_CASE("bounding sphere: the centre lies behind the visible surface, where a solid's is") {
  // Seen only through its front surface, the default (centre: volume) puts the centre
  // where the sphere's is; centre: surface stops at the surface, short by ~0.9 radii.
  const SphereView view({-0.15, 0.08, 0.87}, 0.07);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});
  std::vector<float> scratch;
  mxr::Spheres3d volume, surface;
  mxr::SphereOptions o;
  o.behind = mxr::behind_surface(o.sample);
  CHECK(o.behind == doctest::Approx(0.915).epsilon(0.01));
  const mxr::CameraModel cam = mxr::rectified_left_camera(make_rig());
  mxr::bounding_spheres(blobs, view.disparity, cam, kB, o, scratch, volume);
  mxr::bounding_spheres(blobs, view.disparity, cam, kB, {}, scratch, surface);
  REQUIRE(volume.size() == 1);
  REQUIRE(surface.size() == 1);
  const double true_range = cv::norm(view.centre);
  CHECK(std::abs(cv::norm(volume[0].centre) - true_range) < 0.005 * true_range);
  CHECK(cv::norm(volume[0].centre - view.centre) < 0.004);
  CHECK(volume[0].radius == doctest::Approx(0.07).epsilon(0.03));
  CHECK(true_range - cv::norm(surface[0].centre) > 0.85 * 0.07);  // the old answer, short
  // On the node: the default is the volume; depth_ratio scales how far behind.
  const mxr::Registry reg = body_registry();
  for (const double ratio : {1.0, 0.5}) {
    mxr::NodeRunner r(reg, "body.bounding_sphere", {{"depth_ratio", ratio}}, {"rig"});
    r.push("rig", make_rig(), 0);
    r.push("blobs", blobs, 1);
    r.push("disparity", view.disparity, 1);
    r.run();
    const double behind = cv::norm(r.output<mxr::Spheres3d>("spheres", 0)[0].centre) - cv::norm(surface[0].centre);
    CHECK(behind == doctest::Approx(ratio * (cv::norm(volume[0].centre) - cv::norm(surface[0].centre))).epsilon(0.05));
  }
}

TEST_CASE("median_disparity ignores NaN, zero, negative and a few outliers") {
  cv::Mat d(5, 5, CV_32FC1, cv::Scalar(20));
  d.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(1, 1) = 0;
  d.at<float>(2, 2) = -3;
  d.at<float>(3, 3) = 1000;  // one wild match
  d.at<float>(4, 4) = 1;
  std::vector<float> scratch;
  CHECK(mxr::median_disparity(d, cv::Rect(0, 0, 5, 5), scratch) == 20);
  CHECK(mxr::median_disparity(d, cv::Rect(3, 3, 2, 2), scratch) == 20);  // {20, 20, 1000, 1}
  CHECK(std::isnan(mxr::median_disparity(d, cv::Rect(-10, -10, 11, 11), scratch)));  // NaN only
  CHECK(std::isnan(mxr::median_disparity(d, cv::Rect(20, 20, 4, 4), scratch)));  // outside
}

TEST_CASE("depth models: rig and thesis eq. 4.2.5") {
  const mxr::CameraModel cam = mxr::pinhole_camera(kF, kF, kCx, kCy);
  mxr::SphereOptions o;
  CHECK(mxr::depth_from_disparity(50, cam, kB, o) == doctest::Approx(1.0));
  CHECK(std::isnan(mxr::depth_from_disparity(0, cam, kB, o)));
  o.model = mxr::DepthModel::Thesis;
  o.k1 = 200;
  o.k2 = 0.1;
  CHECK(mxr::depth_from_disparity(155, cam, kB, o) == doctest::Approx(2.1));
  CHECK(std::isnan(mxr::depth_from_disparity(255, cam, kB, o)));
}

TEST_CASE("bounding sphere: blobs without valid disparity give no sphere") {
  const SphereView view({0, 0, 2.0}, 0.1);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});
  std::vector<float> scratch;
  mxr::Spheres3d spheres;
  const mxr::CameraModel cam = mxr::rectified_left_camera(make_rig());
  cv::Mat nan(480, 640, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  mxr::bounding_spheres(blobs, nan, cam, kB, {}, scratch, spheres);
  CHECK(spheres.empty());
  mxr::bounding_spheres(blobs, cv::Mat::zeros(480, 640, CV_32FC1), cam, kB, {}, scratch, spheres);
  CHECK(spheres.empty());
  mxr::bounding_spheres({}, view.disparity, cam, kB, {}, scratch, spheres);
  CHECK(spheres.empty());
  // A blob partly outside the disparity map is clipped, not read out of bounds.
  mxr::Blob2d edge;
  edge.bbox = cv::Rect(620, 460, 40, 40);
  mxr::bounding_spheres({edge}, cv::Mat(480, 640, CV_32FC1, cv::Scalar(25)), cam, kB, {}, scratch,
                        spheres);
  REQUIRE(spheres.size() == 1);
  CHECK(spheres[0].centre.z == doctest::Approx(2.0));
  CHECK_THROWS_AS(mxr::bounding_spheres(blobs, cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), cam, kB,
                                        {}, scratch, spheres),
                  mxr::Error);
}

TEST_CASE("body.bounding_sphere node: rig input or intrinsics params") {
  const mxr::Registry reg = body_registry();
  const SphereView view({-0.2, 0.1, 1.5}, 0.08);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});

  mxr::NodeRunner with_rig(reg, "body.bounding_sphere", mxr::json::object(), {"rig"});
  with_rig.push("rig", make_rig(), 0);
  with_rig.push("blobs", blobs, 1);
  with_rig.push("disparity", view.disparity, 1);
  with_rig.run();
  const auto& a = with_rig.output<mxr::Spheres3d>("spheres", 0);
  REQUIRE(a.size() == 1);
  CHECK(a[0].centre.z == doctest::Approx(1.5).epsilon(0.01));
  CHECK(a[0].centre.x == doctest::Approx(-0.2).epsilon(0.02));

  mxr::NodeRunner with_params(reg, "body.bounding_sphere",
                              {{"fx", kF}, {"cx", kCx}, {"cy", kCy}, {"baseline", kB}});
  with_params.push("blobs", blobs, 1);
  with_params.push("disparity", view.disparity, 1);
  with_params.run();
  const auto& b = with_params.output<mxr::Spheres3d>("spheres", 0);
  REQUIRE(b.size() == 1);
  CHECK(b[0].centre.z == doctest::Approx(a[0].centre.z));

  // The camera is given once: none at all, or a rig edge and params, fail at open.
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(reg, "body.bounding_sphere"), doctest::Contains("no intrinsics"),
                       mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"fx", kF}, {"baseline", kB}}, {"rig"}),
                       doctest::Contains("give the camera once"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"baseline", kB}}, {"rig"}),
                       doctest::Contains("give the baseline once"), mxr::Error);
  CHECK_THROWS_WITH_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"fx", kF}}),
                       doctest::Contains("needs a baseline"), mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"depth_model", "thesis"}}),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"sample", 0}}), mxr::Error);
}
