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
// Times (INT-09..11): a sample's time is the receiver's stamp, trusted only where it can be true. A
// sample stamped after the flight software's clock by more than `max_time_ahead_s` cannot have been received yet: a
// forward jump, refused (`time_ahead`). A sample stamped before the newest accepted one of its stream by more than
// `max_reorder_s` is a backward jump, refused (`time_behind`). Neither moves the stream's reference, so the next good
// sample is compared with the last good one. After a backward jump the first wheel sample newer than the reference
// again carries the ticks of the whole jump over one period: it is passed on as the start of a new sequence (no speed
// for its interval).
//
// Why: without the first rule a forward-shifted run of samples lands in the tracker ahead of the real ones, the real
// ones are dropped as late when the jump ends, and the first real sample after the shifted run closes a 10-ms interval
// with the ticks of the whole jump: a speed spike into the state (0.3 s at +0.15 s on the simulator's drive: 2 speed
// divergences and a reset). One SocketCAN receiver stamps a stream in order, hence a reorder tolerance of 0 by default:
// a tolerance lets reordered frames reach the tracker's late insertion, but also lets a jump smaller than it interleave
// shifted ticks with real ones (a zigzag of speeds).
//
// Limits: a forward jump smaller than the receive latency (the CAN task's period, 10 ms) is not seen; the interval at
// its end is shortened, its speed raised by up to period / (period − jump), bounded by the wheel speed limit, and the
// tick totals still conserve the distance. A lasting disagreement of the clocks keeps a stream refused (counted) rather
// than placed at the wrong time.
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
  double max_time_ahead_s = 0.002;     // a sample stamped later than the clock by more than this is refused
  double max_reorder_s = 0.0;          // ... and one older than its stream's newest accepted sample by more
};

struct InputGateCounters {
  std::uint64_t gyro_non_finite = 0;
  std::uint64_t gyro_out_of_range = 0;
  std::uint64_t wheel_out_of_range = 0;
  std::uint64_t wheel_rebased = 0;
  std::uint64_t time_ahead = 0;   // gyro and wheel samples stamped in the clock's future (a forward jump)
  std::uint64_t time_behind = 0;  // ... and too far behind their stream's newest sample (a backward jump)
  [[nodiscard]] std::uint64_t rejected() const noexcept {
    return gyro_non_finite + gyro_out_of_range + wheel_out_of_range + time_ahead + time_behind;
  }
  [[nodiscard]] std::uint64_t time_faults() const noexcept { return time_ahead + time_behind; }
};

class InputGate {
 public:
  // kConfig for non-positive limits or geometry, or negative time tolerances.
  [[nodiscard]] Status init(const InputGateConfig& config, const odometry::WheelGeometry& wheels) noexcept;
  // `now`: the flight software's clock when the sample was read (invalid: no clock, the lead is not checked).
  // kOk: pass the sample on (a wheel sample may have become the first of a new sequence); kInvalidInput: a value
  // refused; kStale: a time refused. Both counted.
  [[nodiscard]] Status check(odometry::GyroSample& sample, Timestamp now) noexcept;
  [[nodiscard]] Status check(odometry::WheelSample& sample, Timestamp now) noexcept;
  [[nodiscard]] const InputGateCounters& counters() const noexcept { return counters_; }

 private:
  // kStale (counted) when `time` is ahead of `now` or too far behind `newest`, the stream's newest accepted time.
  [[nodiscard]] Status check_time(Timestamp time, Timestamp now, Timestamp newest) noexcept;

  InputGateConfig config_{};
  Duration max_ahead_{};
  Duration max_reorder_{};
  double metres_per_tick_ = 0.0;
  Timestamp newest_gyro_ = Timestamp::invalid();
  bool have_wheel_ = false;
  Timestamp last_time_{};  // the newest accepted wheel sample: the reference of the speed check
  std::int64_t last_left_ = 0;
  std::int64_t last_right_ = 0;
  std::uint32_t refused_in_a_row_ = 0;
  bool resequence_ = false;  // a wheel sample was refused as behind: the next newer one starts a new sequence
  InputGateCounters counters_{};
};

}  // namespace cairn::integrity
