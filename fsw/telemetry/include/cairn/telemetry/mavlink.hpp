#pragma once
// MAVLink 2 frames (mavlink.io, "Serialization"): STX 0xFD, payload length, incompatibility and compatibility
// flags (0: unsigned), sequence, system and component id, 24-bit message id, the payload with its trailing zero
// bytes cut off, and CRC-16/MCRF4XX over everything after STX followed by the message's CRC_EXTRA. Field order,
// types and CRC_EXTRA are those of the official definitions (minimal.xml HEARTBEAT, common.xml ODOMETRY, as
// node-mavlink's mavlink-mappings ships them): base fields sorted by type size, largest first, then the
// extensions in XML order. Everything is little-endian. docs/mavlink.md says what cairn puts in each field.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "cairn/core/status.hpp"

namespace cairn::telemetry::mavlink {

inline constexpr std::uint8_t kStx = 0xFD;
inline constexpr std::size_t kHeaderSize = 10;  // STX .. msgid
inline constexpr std::size_t kChecksumSize = 2;
inline constexpr std::size_t kMaxPayloadSize = 255;
inline constexpr std::size_t kMaxFrameSize = kHeaderSize + kMaxPayloadSize + kChecksumSize;  // unsigned frames

// CRC-16/MCRF4XX: poly 0x1021 reflected (0x8408), init 0xFFFF, no final XOR; check value ("123456789") 0x6F91.
inline constexpr std::uint16_t kCrcInit = 0xFFFF;
[[nodiscard]] constexpr std::uint16_t crc_mcrf4xx(std::span<const std::uint8_t> bytes,
                                                  std::uint16_t crc = kCrcInit) noexcept {
  for (const std::uint8_t b : bytes) {
    std::uint8_t t = static_cast<std::uint8_t>(b ^ (crc & 0xFFu));
    t = static_cast<std::uint8_t>(t ^ (t << 4));
    crc = static_cast<std::uint16_t>((crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4));
  }
  return crc;
}

// A message's id, its CRC_EXTRA (the seed of its field list) and its untruncated payload size.
struct MessageInfo {
  std::uint32_t id;
  std::uint8_t crc_extra;
  std::uint8_t payload_size;
};
inline constexpr MessageInfo kHeartbeatInfo{0, 50, 9};
inline constexpr MessageInfo kOdometryInfo{331, 91, 233};

// The enumeration values cairn sends (common.xml / minimal.xml).
inline constexpr std::uint8_t kMavTypeOnboardController = 18;   // MAV_TYPE_ONBOARD_CONTROLLER
inline constexpr std::uint8_t kMavAutopilotInvalid = 8;         // MAV_AUTOPILOT_INVALID: not a flight controller
inline constexpr std::uint8_t kMavStateStandby = 3;             // MAV_STATE_*
inline constexpr std::uint8_t kMavStateActive = 4;
inline constexpr std::uint8_t kMavStateCritical = 5;
inline constexpr std::uint8_t kMavlinkVersion = 3;              // HEARTBEAT.mavlink_version
inline constexpr std::uint8_t kMavFrameBodyFrd = 12;            // MAV_FRAME_BODY_FRD
inline constexpr std::uint8_t kMavFrameLocalFrd = 20;           // MAV_FRAME_LOCAL_FRD
inline constexpr std::uint8_t kMavEstimatorTypeVio = 3;         // MAV_ESTIMATOR_TYPE_VIO
inline constexpr std::uint8_t kMavCompIdVisualInertialOdometry = 197;  // MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY

// HEARTBEAT (#0).
struct Heartbeat {
  std::uint32_t custom_mode = 0;
  std::uint8_t type = kMavTypeOnboardController;
  std::uint8_t autopilot = kMavAutopilotInvalid;
  std::uint8_t base_mode = 0;
  std::uint8_t system_status = kMavStateStandby;
  std::uint8_t mavlink_version = kMavlinkVersion;
};

// ODOMETRY (#331) with its extensions reset_counter, estimator_type, quality.
struct Odometry {
  std::uint64_t time_usec = 0;
  std::uint8_t frame_id = kMavFrameLocalFrd;
  std::uint8_t child_frame_id = kMavFrameBodyFrd;
  std::array<float, 3> position{};                 // x, y, z
  std::array<float, 4> q{1.0F, 0.0F, 0.0F, 0.0F};  // w, x, y, z
  std::array<float, 3> velocity{};                 // vx, vy, vz
  std::array<float, 3> angular_rate{};             // rollspeed, pitchspeed, yawspeed
  std::array<float, 21> pose_covariance{};         // row-major upper triangle of the 6x6 (x y z roll pitch yaw)
  std::array<float, 21> velocity_covariance{};     // likewise (vx vy vz rollspeed pitchspeed yawspeed)
  std::uint8_t reset_counter = 0;
  std::uint8_t estimator_type = kMavEstimatorTypeVio;
  std::int8_t quality = 0;                         // -1 failed, 0 unknown, 1 worst .. 100 best
};

// The payloads, untruncated, in wire order (the payload_size of their MessageInfo).
void write_payload(const Heartbeat& m, std::span<std::uint8_t, kHeartbeatInfo.payload_size> out) noexcept;
void write_payload(const Odometry& m, std::span<std::uint8_t, kOdometryInfo.payload_size> out) noexcept;

// Frames messages of one system and component into caller-provided buffers; one sequence number per frame,
// shared by every message (mavlink.io), consumed only by a frame that was written. No heap, no exceptions.
class FrameEncoder {
 public:
  FrameEncoder(std::uint8_t system_id, std::uint8_t component_id) noexcept
      : system_id_(system_id), component_id_(component_id) {}
  // The frame's size, or kFull when `out` is shorter than the frame.
  [[nodiscard]] Result<std::size_t> encode(const Heartbeat& m, std::span<std::uint8_t> out) noexcept;
  [[nodiscard]] Result<std::size_t> encode(const Odometry& m, std::span<std::uint8_t> out) noexcept;
  [[nodiscard]] std::uint8_t next_sequence() const noexcept { return sequence_; }

 private:
  [[nodiscard]] Result<std::size_t> frame(const MessageInfo& info, std::span<const std::uint8_t> payload,
                                          std::span<std::uint8_t> out) noexcept;
  std::uint8_t system_id_;
  std::uint8_t component_id_;
  std::uint8_t sequence_ = 0;
};

// The payload length a MAVLink 2 sender puts on the wire: trailing zero bytes cut, at least one byte kept.
[[nodiscard]] constexpr std::size_t truncated_length(std::span<const std::uint8_t> payload) noexcept {
  std::size_t n = payload.size();
  while (n > 1 && payload[n - 1] == 0) --n;
  return n;
}

}  // namespace cairn::telemetry::mavlink
