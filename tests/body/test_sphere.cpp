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

// A sphere seen through the rig: its silhouette as a mask, and a disparity map with the
// sphere's depth (f B / Z) on the silhouette and NaN elsewhere.
struct SphereView {
  cv::Point3d centre;
  double radius;
  cv::Point2d pixel;
  cv::Mat mask, disparity;
  SphereView(cv::Point3d c, double r) : centre(c), radius(r) {
    pixel = {kF * c.x / c.z + kCx, kF * c.y / c.z + kCy};
    mask = cv::Mat::zeros(480, 640, CV_8UC1);
    cv::circle(mask, cv::Point(static_cast<int>(std::lround(pixel.x)), static_cast<int>(std::lround(pixel.y))),
               static_cast<int>(std::lround(kF * r / c.z)), cv::Scalar(255), cv::FILLED);
    disparity = cv::Mat(480, 640, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
    disparity.setTo(cv::Scalar(kF * kB / c.z), mask);
  }
};

}  // namespace

TEST_CASE("bounding sphere: a sphere through a known rig is recovered") {
  const SphereView view({0.1, -0.05, 1.0}, 0.05);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});
  REQUIRE(blobs.size() == 1);
  std::vector<float> scratch;
  mxr::Spheres3d spheres;
  mxr::bounding_spheres(blobs, view.disparity, mxr::pinhole_from_rig(make_rig()), {}, scratch, spheres);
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
  mxr::Pinhole cam{kF, kF, kCx, kCy, kB};
  mxr::SphereOptions o;
  CHECK(mxr::depth_from_disparity(50, cam, o) == doctest::Approx(1.0));
  CHECK(std::isnan(mxr::depth_from_disparity(0, cam, o)));
  o.model = mxr::DepthModel::Thesis;
  o.k1 = 200;
  o.k2 = 0.1;
  CHECK(mxr::depth_from_disparity(155, cam, o) == doctest::Approx(2.1));
  CHECK(std::isnan(mxr::depth_from_disparity(255, cam, o)));
}

TEST_CASE("bounding sphere: blobs without valid disparity give no sphere") {
  const SphereView view({0, 0, 2.0}, 0.1);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});
  std::vector<float> scratch;
  mxr::Spheres3d spheres;
  const mxr::Pinhole cam = mxr::pinhole_from_rig(make_rig());
  cv::Mat nan(480, 640, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  mxr::bounding_spheres(blobs, nan, cam, {}, scratch, spheres);
  CHECK(spheres.empty());
  mxr::bounding_spheres(blobs, cv::Mat::zeros(480, 640, CV_32FC1), cam, {}, scratch, spheres);
  CHECK(spheres.empty());
  mxr::bounding_spheres({}, view.disparity, cam, {}, scratch, spheres);
  CHECK(spheres.empty());
  // A blob partly outside the disparity map is clipped, not read out of bounds.
  mxr::Blob2d edge;
  edge.bbox = cv::Rect(620, 460, 40, 40);
  mxr::bounding_spheres({edge}, cv::Mat(480, 640, CV_32FC1, cv::Scalar(25)), cam, {}, scratch, spheres);
  REQUIRE(spheres.size() == 1);
  CHECK(spheres[0].centre.z == doctest::Approx(2.0));
  CHECK_THROWS_AS(mxr::bounding_spheres(blobs, cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), cam, {},
                                        scratch, spheres),
                  mxr::Error);
}

TEST_CASE("body.bounding_sphere node: rig input or intrinsics params") {
  const mxr::Registry reg = body_registry();
  const SphereView view({-0.2, 0.1, 1.5}, 0.08);
  const mxr::Blobs2d blobs = mxr::find_blobs(view.mask, {});

  mxr::NodeRunner with_rig(reg, "body.bounding_sphere");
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

  mxr::NodeRunner no_camera(reg, "body.bounding_sphere");
  no_camera.push("blobs", blobs, 1);
  no_camera.push("disparity", view.disparity, 1);
  CHECK_THROWS_AS(no_camera.run(), mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"depth_model", "thesis"}}),
                  mxr::Error);
  CHECK_THROWS_AS(mxr::NodeRunner(reg, "body.bounding_sphere", {{"sample", 0}}), mxr::Error);
}
