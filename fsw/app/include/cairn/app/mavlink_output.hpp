#pragma once
// cairn-fsw's MAVLink 2 output to an autopilot (docs/mavlink.md): HEARTBEAT once a second and ODOMETRY at the
// pose rate, framed by fsw/telemetry's mavlink.hpp and sent on a DatagramLink of their own. Init sizes
// nothing: the frame buffer is a member, so sending makes no heap call.
#include <array>
#include <cstdint>
#include <span>

#include "cairn/app/fsw_config.hpp"
#include "cairn/core/time.hpp"
#include "cairn/hal/datagram_link.hpp"
#include "cairn/slam/rover_slam.hpp"
#include "cairn/telemetry/mavlink.hpp"
#include "cairn/telemetry/mavlink_odometry.hpp"
#include "cairn/telemetry/packets.hpp"

namespace cairn::app {

struct MavlinkCounters {
  std::uint64_t heartbeats = 0;     // sent
  std::uint64_t odometry = 0;       // sent
  std::uint64_t send_failures = 0;  // frames the link refused (counted, never fatal)
};

inline constexpr Duration kMavlinkHeartbeatPeriod = Duration::seconds(1);

class MavlinkOutput {
 public:
  // A null link leaves the output off.
  void init(const MavlinkSettings& settings, hal::DatagramLink* link) noexcept;
  [[nodiscard]] bool enabled() const noexcept { return link_ != nullptr; }
  // A period has passed since the last HEARTBEAT (or none was sent yet).
  [[nodiscard]] bool heartbeat_due(Timestamp now) const noexcept {
    return link_ != nullptr && (!last_heartbeat_.valid() || now - last_heartbeat_ >= kMavlinkHeartbeatPeriod);
  }
  void send_heartbeat(Timestamp now, telemetry::EstimatorMode mode) noexcept;
  void send_odometry(const telemetry::mavlink::Odometry& m) noexcept;
  [[nodiscard]] const MavlinkCounters& counters() const noexcept { return counters_; }

 private:
  bool send(const Result<std::size_t>& framed) noexcept;
  hal::DatagramLink* link_ = nullptr;
  telemetry::mavlink::FrameEncoder encoder_{1, telemetry::mavlink::kMavCompIdVisualInertialOdometry};
  std::array<std::uint8_t, telemetry::mavlink::kMaxFrameSize> frame_{};
  Timestamp last_heartbeat_ = Timestamp::invalid();
  MavlinkCounters counters_{};
};

// ODOMETRY.quality from the estimator's mode: -1 faulted (the spec's "failed"), 0 not yet predicting (unknown),
// 100 tracking (a vision update within the staleness limit), 50 dead reckoning on wheels and gyro, 10 on the
// motion model alone. HEARTBEAT.system_status: CRITICAL, STANDBY, ACTIVE likewise.
[[nodiscard]] std::int8_t odometry_quality(telemetry::EstimatorMode mode, bool odometry_in_use) noexcept;
[[nodiscard]] std::uint8_t system_status(telemetry::EstimatorMode mode) noexcept;

// The robot block of the estimator (pose, v_W, ω_W and their covariance) in cairn's frames, stamped `time`.
[[nodiscard]] telemetry::mavlink::CairnMotion motion_of(const slam::RoverSlam& slam, Timestamp time) noexcept;

}  // namespace cairn::app
