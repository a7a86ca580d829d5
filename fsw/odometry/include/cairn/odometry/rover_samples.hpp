#pragma once
// From validated rover CAN frames (docs/can-icd.md) to typed, timestamped sensor samples for the motion model:
// wheel ticks unwrapped across the 24-bit rollover, gyro and accelerometer vectors in the body frame, and the
// unicycle / Ackermann velocity messages. Runtime path: no heap, bounded work per frame.
#include <array>
#include <cstdint>
#include <string_view>

#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/hal/can_bus.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/frame_validator.hpp"

namespace cairn::odometry {

struct WheelSample {
  Timestamp time{};
  // Ticks accumulated since the first frame of the sequence, unwrapped: they never roll over.
  std::int64_t left_ticks = 0;
  std::int64_t right_ticks = 0;
  // Increments since the previous accepted wheel frame (0 for the first of a sequence).
  std::int32_t left_delta = 0;
  std::int32_t right_delta = 0;
  bool first = true;  // no previous frame: the deltas carry no motion
  bool left_fault = false;
  bool right_fault = false;
  bool left_stalled = false;
  bool right_stalled = false;
};

struct GyroSample {
  Timestamp time{};
  std::array<double, 3> rate{};  // rad/s, body frame (x fwd, y left, z up)
  std::uint8_t sample_counter = 0;  // the 4-bit IMU sample counter
  bool fault = false;
  bool saturated = false;
};

struct AccelSample {
  Timestamp time{};
  std::array<double, 3> specific_force{};  // m/s^2, body frame
  bool fault = false;
  bool saturated = false;
};

struct VelocitySample {
  Timestamp time{};
  double speed = 0.0;     // m/s along body x
  double yaw_rate = 0.0;  // rad/s about body z
  bool valid = false;
};

struct AckermannSample {
  Timestamp time{};
  double speed = 0.0;           // m/s
  double steering_angle = 0.0;  // rad, positive left
  bool valid = false;
};

enum class SampleKind : std::uint8_t { kNone, kWheel, kGyro, kAccel, kVelocity, kAckermann };

// One decoded frame: `kind` says which member holds it.
struct RoverSample {
  SampleKind kind = SampleKind::kNone;
  WheelSample wheel{};
  GyroSample gyro{};
  AccelSample accel{};
  VelocitySample velocity{};
  AckermannSample ackermann{};
};

// Half the 24-bit encoder range: increments between two frames are read as the signed residue in
// [-2^23, 2^23) (docs/can-icd.md, "Rollover").
inline constexpr std::int64_t kWheelTickModulus = std::int64_t{1} << 24;
[[nodiscard]] constexpr std::int32_t wheel_tick_delta(std::uint32_t previous, std::uint32_t current) noexcept {
  const std::int64_t half = kWheelTickModulus / 2;
  const std::int64_t d = (static_cast<std::int64_t>(current) - static_cast<std::int64_t>(previous) + half) %
                         kWheelTickModulus;
  return static_cast<std::int32_t>((d < 0 ? d + kWheelTickModulus : d) - half);
}

struct RoverSampleCounters {
  std::uint64_t wheel = 0;
  std::uint64_t gyro = 0;
  std::uint64_t accel = 0;
  std::uint64_t velocity = 0;
  std::uint64_t ackermann = 0;
  std::uint64_t faults = 0;  // samples with a fault bit set (still delivered, flagged)
};

class RoverFrameDecoder {
 public:
  // Resolves the rover messages and signals in `tables` (which must outlive the decoder) by their ICD names.
  // Messages absent from the tables are simply never produced; a message present with a missing or
  // mis-sized signal is kConfig.
  [[nodiscard]] Status init(const DbcTables& tables, const FrameValidatorConfig& config = {}) noexcept;
  // After a kConfig from init(): the message and the signal that is missing or mis-sized (empty signal when
  // the validator refused the message's COUNTER or CHECKSUM).
  [[nodiscard]] std::string_view refused_message() const noexcept { return refused_message_; }
  [[nodiscard]] std::string_view refused_signal() const noexcept { return refused_signal_; }

  // Validates and decodes one frame. kOk with `out` filled; kNotFound for ids that are no rover sensor
  // message; kInvalidInput when the validator rejected the frame (see validator().counters()).
  [[nodiscard]] Status decode(const hal::CanFrame& frame, RoverSample& out) noexcept;

  // Starts every sequence afresh (after a bus reopen): the next wheel frame is a first frame.
  void reset() noexcept;

  [[nodiscard]] const FrameValidator& validator() const noexcept { return validator_; }
  [[nodiscard]] const RoverSampleCounters& counters() const noexcept { return counters_; }

 private:
  static constexpr int kMaxFields = 6;
  struct Binding {
    const MessageDef* message = nullptr;
    std::array<std::int32_t, kMaxFields> signal{};  // indices into tables.signals, in the order of the ICD
  };
  [[nodiscard]] double value(const Binding& b, int field, const hal::CanFrame& f) const noexcept;
  [[nodiscard]] std::uint64_t raw(const Binding& b, int field, const hal::CanFrame& f) const noexcept;
  [[nodiscard]] Status bind(SampleKind kind, Binding& b) noexcept;
  void decode_wheel(const hal::CanFrame& f, WheelSample& s) noexcept;

  const DbcTables* tables_ = nullptr;
  FrameValidator validator_;
  Binding wheel_{}, gyro_{}, accel_{}, velocity_{}, ackermann_{};
  bool wheel_seen_ = false;
  std::uint32_t last_left_raw_ = 0;
  std::uint32_t last_right_raw_ = 0;
  std::int64_t left_total_ = 0;
  std::int64_t right_total_ = 0;
  RoverSampleCounters counters_{};
  std::string_view refused_message_;
  std::string_view refused_signal_;
};

}  // namespace cairn::odometry
