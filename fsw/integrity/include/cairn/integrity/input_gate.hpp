#pragma once
// The plausibility gate between the CAN decoder and the odometry tracker: a decoded value that no rover can
// produce (a NaN or an infinity in a gyro rate, a rate beyond the sensor's range, a wheel tick jump faster than
// the rover can drive) is refused and counted here, so it never reaches the tracker or the state. The DBC's
// integer signals cannot carry a NaN on the bus; a corrupted decode, a bad scale or an injected fault can.
//
// Wheels: the implied speed of each wheel is computed against the last ACCEPTED wheel sample, so a single
// spike is refused and the next good sample is used as if the spike never came. A persistent step (a decoder
// that re-based its tick totals) would otherwise be refused forever: after `rebase_after` refusals in a row the
// sample is passed on as the start of a new sequence (WheelSample::first), which the tracker treats as an
// interval without wheel speed.
//
// No heap, O(1) per sample.
#include <cstdint>

#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/odometry/odometry_tracker.hpp"
#include "cairn/odometry/rover_samples.hpp"

namespace cairn::integrity {

struct InputGateConfig {
  double max_gyro_rate_radps = 3.3;    // per axis: GYRO_RATES carries ±3.2767 rad/s (docs/can-icd.md)
  double max_wheel_speed_mps = 5.0;    // per wheel
  std::uint32_t rebase_after = 5;      // refused wheel samples in a row before a new sequence is started
};

struct InputGateCounters {
  std::uint64_t gyro_non_finite = 0;
  std::uint64_t gyro_out_of_range = 0;
  std::uint64_t wheel_out_of_range = 0;
  std::uint64_t wheel_rebased = 0;
  [[nodiscard]] std::uint64_t rejected() const noexcept {
    return gyro_non_finite + gyro_out_of_range + wheel_out_of_range;
  }
};

class InputGate {
 public:
  // kConfig for non-positive limits or geometry.
  [[nodiscard]] Status init(const InputGateConfig& config, const odometry::WheelGeometry& wheels) noexcept;
  // kOk: pass the sample on (a wheel sample may have become the first of a new sequence); kInvalidInput: refused
  // and counted.
  [[nodiscard]] Status check(odometry::GyroSample& sample) noexcept;
  [[nodiscard]] Status check(odometry::WheelSample& sample) noexcept;
  [[nodiscard]] const InputGateCounters& counters() const noexcept { return counters_; }

 private:
  InputGateConfig config_{};
  double metres_per_tick_ = 0.0;
  bool have_wheel_ = false;
  Timestamp last_time_{};
  std::int64_t last_left_ = 0;
  std::int64_t last_right_ = 0;
  std::uint32_t refused_in_a_row_ = 0;
  InputGateCounters counters_{};
};

}  // namespace cairn::integrity
