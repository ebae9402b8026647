#include "nodes/marker/smooth.hpp"

#include <algorithm>

namespace mxr::marker {

namespace {

// The weight of the new sample in an exponential low-pass of cutoff `hz` sampled after
// `dt` seconds (the discrete first-order filter of the One Euro paper).
double alpha(double hz, double dt) { return 1.0 / (1.0 + 1.0 / (2 * CV_PI * hz * dt)); }

}  // namespace

void PoseSmoother::apply(Marker& m, double size, Nanos time) {
  const cv::Quatd q = cv::Quatd::createFromRotMat(m.rotation);  // from the Matx: no allocation
  auto [it, first] = tracks_.try_emplace(m.id);
  Track& t = it->second;
  if (first || time - t.time > kLost) {
    t = {time, m.translation, {0, 0, 0}, q, {0, 0, 0}};
    return;
  }
  const double dt = std::max(static_cast<double>(time - t.time) * 1e-9, 1e-4);
  const double a_speed = alpha(config_.d_cutoff, dt);

  t.velocity += a_speed * ((m.translation - t.translation) / dt - t.velocity);
  const double cutoff_t = config_.min_cutoff + config_.beta * cv::norm(t.velocity) / size;
  t.translation += alpha(cutoff_t, dt) * (m.translation - t.translation);

  // The turn since the filtered pose as a rotation vector (q and -q are one rotation: the
  // shorter turn). Velocities are low-passed as vectors, then their norm taken, so that
  // noise in opposite directions cancels instead of adding up as speed.
  cv::Quatd turn = q * t.rotation.conjugate();
  if (turn.w < 0) turn = -turn;
  t.angular_velocity += a_speed * (turn.toRotVec(cv::QUAT_ASSUME_UNIT) / dt - t.angular_velocity);
  const double cutoff_r = config_.min_cutoff + config_.beta * cv::norm(t.angular_velocity);
  t.rotation = cv::Quatd::slerp(t.rotation, q, alpha(cutoff_r, dt)).normalize();
  t.time = time;

  m.translation = t.translation;
  m.rotation = t.rotation.toRotMat3x3(cv::QUAT_ASSUME_UNIT);
}

}  // namespace mxr::marker
