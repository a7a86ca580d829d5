// MAVLink output of cairn-fsw (mavlink_output.hpp).
#include "cairn/app/mavlink_output.hpp"

#include "cairn/estimation/state_layout.hpp"

namespace cairn::app {

namespace mav = telemetry::mavlink;

void MavlinkOutput::init(const MavlinkSettings& settings, hal::DatagramLink* link) noexcept {
  link_ = link;
  encoder_ = mav::FrameEncoder(settings.system_id, settings.component_id);
  last_heartbeat_ = Timestamp::invalid();
  counters_ = {};
}

bool MavlinkOutput::send(const Result<std::size_t>& framed) noexcept {
  if (!framed.ok()) return false;
  if (ok(link_->send(std::span<const std::uint8_t>(frame_.data(), framed.value())))) return true;
  ++counters_.send_failures;
  return false;
}

void MavlinkOutput::send_heartbeat(Timestamp now, telemetry::EstimatorMode mode) noexcept {
  if (link_ == nullptr) return;
  last_heartbeat_ = now;
  mav::Heartbeat h;
  h.system_status = system_status(mode);
  if (send(encoder_.encode(h, frame_))) ++counters_.heartbeats;
}

void MavlinkOutput::send_odometry(const mav::Odometry& m) noexcept {
  if (link_ == nullptr) return;
  if (send(encoder_.encode(m, frame_))) ++counters_.odometry;
}

std::int8_t odometry_quality(telemetry::EstimatorMode mode, bool odometry_in_use) noexcept {
  switch (mode) {
    case telemetry::EstimatorMode::kFault: return -1;
    case telemetry::EstimatorMode::kUninitialised:
    case telemetry::EstimatorMode::kInitialising: return 0;
    case telemetry::EstimatorMode::kTracking:
    case telemetry::EstimatorMode::kCameraOnly: return 100;
    case telemetry::EstimatorMode::kDeadReckoning: return odometry_in_use ? 50 : 10;
  }
  return 0;
}

std::uint8_t system_status(telemetry::EstimatorMode mode) noexcept {
  switch (mode) {
    case telemetry::EstimatorMode::kFault: return mav::kMavStateCritical;
    case telemetry::EstimatorMode::kUninitialised:
    case telemetry::EstimatorMode::kInitialising: return mav::kMavStateStandby;
    case telemetry::EstimatorMode::kTracking:
    case telemetry::EstimatorMode::kCameraOnly:
    case telemetry::EstimatorMode::kDeadReckoning: return mav::kMavStateActive;
  }
  return mav::kMavStateStandby;
}

mav::CairnMotion motion_of(const slam::RoverSlam& slam, Timestamp time) noexcept {
  namespace robot = estimation::robot;
  const slam::RoverPoseEstimate e = slam.estimate();
  mav::CairnMotion m;
  m.time = time;
  m.eta_world_body = e.eta_map_body;
  const estimation::EkfState& x = slam.estimator().state();
  if (x.dim() < robot::kCameraDim) return m;  // not initialised: identity at rest, zero covariance
  m.velocity_world = x.segment<3>(robot::kVelocity);
  m.angular_velocity_world = x.segment<3>(robot::kAngularVelocity);
  // [p, q, v, ω] (13) to [p, δθ, v, ω] (12): the quaternion's error as RoverSlam::estimate() maps it.
  const Eigen::Vector4d q = x.segment<4>(robot::kQuaternion);
  const double qn = q.norm() > 0.0 ? q.norm() : 1.0;
  Eigen::Matrix<double, mav::motion::kDim, robot::kCameraDim> j =
      Eigen::Matrix<double, mav::motion::kDim, robot::kCameraDim>::Zero();
  j.block<3, 3>(mav::motion::kPosition, robot::kPosition).setIdentity();
  j.block<3, 4>(mav::motion::kAttitude, robot::kQuaternion) =
      2.0 * quat_right_matrix(quat_conjugate(q / qn)).bottomRows<3>() / qn;
  j.block<6, 6>(mav::motion::kVelocity, robot::kVelocity).setIdentity();
  const Eigen::Matrix<double, robot::kCameraDim, robot::kCameraDim> p =
      x.cov_block<robot::kCameraDim, robot::kCameraDim>(0, 0);
  m.covariance = j * p * j.transpose();
  return m;
}

}  // namespace cairn::app
