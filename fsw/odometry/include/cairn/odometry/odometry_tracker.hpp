#pragma once
// From the decoded wheel and gyro sample streams to the motion model's inputs, interval by interval, in time
// order: samples are buffered over a fixed time horizon, so late ones still land in order (ODO-17, ODO-19).
//
// The idea is PX4 EKF2's fusion horizon: the estimator runs a fixed delay behind the newest data, so a sample
// that arrives late but inside the horizon still lands in its place in time. Each stream is held in a
// fixed-capacity, time-ordered buffer; next_input() cuts the timeline at every sample time and gives the input
// that holds over each piece (cursor, t_end]:
//   - wheels: a wheel sample at t_k closes the interval (t_{k-1}, t_k]; its forward speed and yaw rate are the
//     unwrapped tick differences of the two samples over t_k − t_{k-1} (differential drive, Eq. in
//     rover_motion_model.hpp). Using totals rather than the decoder's per-frame deltas keeps a late-inserted
//     sample exact: the decoder unwrapped it relative to whatever frame came before it on the bus.
//   - gyro: a sample at t_j is the mean rate over (t_{j-1}, t_j] (an integrating IMU), rotated into the body
//     frame with the configured mounting and scale.
//   - timeouts: a gap between two samples longer than the stream's timeout, a faulted sample, a sequence
//     restart (WheelSample::first) or no sample at all for longer than the timeout makes that stream invalid
//     over the interval (the motion model then falls back to gyro-only or wheels-only propagation). While the
//     newest sample is younger than the timeout, its value is held.
// Sample admission (push): a sample at or before the end of the inputs already handed out, or older than newest − horizon, is
// dropped as late; one with the time of a buffered sample is a duplicate; a full buffer drops the newcomer. All
// are counted. No heap: the buffers live inside the object.
#include <array>
#include <cstddef>
#include <cstdint>

#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/estimation/rover_motion_model.hpp"
#include "cairn/odometry/rover_samples.hpp"

namespace cairn::odometry {

// Samples held per stream: 100 Hz wheels and 200 Hz gyro over a horizon of up to ~0.5 s, plus what arrives
// between two runs of the estimate task.
inline constexpr std::size_t kTrackerCapacity = 160;

struct WheelGeometry {
  double wheel_radius_m = 0.15;
  double track_width_m = 0.60;
  double ticks_per_revolution = 4096.0;
};

struct GyroMounting {
  // R_body_sensor, row-major: body rate = scale · R_body_sensor · sensor rate.
  std::array<double, 9> body_from_sensor{1, 0, 0, 0, 1, 0, 0, 0, 1};
  double scale = 1.0;
};

struct OdometryTrackerConfig {
  WheelGeometry wheels{};
  GyroMounting gyro{};
  Duration fusion_horizon = Duration::milliseconds(60);  // how far behind the newest sample the estimator runs
  Duration wheel_timeout = Duration::milliseconds(50);   // 5 missed frames at 100 Hz
  Duration gyro_timeout = Duration::milliseconds(25);    // 5 missed frames at 200 Hz
  bool use_wheels = true;
  bool use_gyro = true;  // false: the rover has no gyro (MRCLAM), every input says gyro_valid = false
};

struct OdometryTrackerCounters {
  std::uint64_t wheel_accepted = 0;
  std::uint64_t gyro_accepted = 0;
  std::uint64_t late_inserted = 0;   // arrived after a newer sample, inside the horizon: put in its place
  std::uint64_t late_dropped = 0;    // older than the horizon, or inside an interval already handed out
  std::uint64_t duplicates = 0;      // the time of a buffered sample
  std::uint64_t overflow = 0;        // the buffer was full
  std::uint64_t invalid = 0;         // non-finite values or an invalid time
  std::uint64_t wheel_timeouts = 0;  // intervals handed out without a usable wheel speed
  std::uint64_t gyro_timeouts = 0;   // intervals handed out without a usable gyro rate
  std::uint64_t inputs = 0;          // intervals handed out
};

// (v, ω) of a differential drive from tick increments over dt seconds (dt > 0).
struct WheelRates {
  double forward_speed = 0.0;  // m/s
  double yaw_rate = 0.0;       // rad/s, positive left (right wheel faster)
};
[[nodiscard]] WheelRates wheel_rates(std::int64_t left_ticks, std::int64_t right_ticks, double dt,
                                     const WheelGeometry& g) noexcept;

class OdometryTracker {
 public:
  // kConfig for a non-positive geometry, scale, horizon or timeout, or a non-finite mounting.
  [[nodiscard]] Status init(const OdometryTrackerConfig& config) noexcept;
  // Forgets every sample; the next input starts at `start` (invalid: at the first sample pushed).
  void reset(Timestamp start = Timestamp::invalid()) noexcept;

  // kOk when buffered; kStale (late), kInvalidInput (duplicate time, non-finite), kFull (overflow): counted.
  [[nodiscard]] Status push(const WheelSample& sample) noexcept;
  [[nodiscard]] Status push(const GyroSample& sample) noexcept;

  // The next piece of the timeline after the cursor, ending at the next sample time or `t_until`, whichever is
  // first: `u` holds over (cursor, t_end]. kEmpty when the cursor has reached t_until (or there is no start yet).
  // Call in a loop until kEmpty; each call does bounded work (O(capacity)).
  [[nodiscard]] Status next_input(Timestamp t_until, estimation::RoverInput& u, Timestamp& t_end) noexcept;

  // The newest sample time of either stream, and that minus the horizon (invalid before any sample).
  [[nodiscard]] Timestamp newest_time() const noexcept { return newest_; }
  [[nodiscard]] Timestamp fusion_time() const noexcept {
    return newest_.valid() ? newest_ - config_.fusion_horizon : Timestamp::invalid();
  }
  // The newest buffered sample time of either stream at or before t (invalid when there is none): where a
  // prediction can end without cutting an interval that a later sample would still close.
  [[nodiscard]] Timestamp newest_sample_at_or_before(Timestamp t) const noexcept;
  // Where the inputs handed out so far end (invalid before the first).
  [[nodiscard]] Timestamp cursor() const noexcept { return cursor_; }
  [[nodiscard]] const OdometryTrackerCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const OdometryTrackerConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::size_t buffered_wheel() const noexcept { return wheel_.size; }
  [[nodiscard]] std::size_t buffered_gyro() const noexcept { return gyro_.size; }

 private:
  struct WheelEntry {
    Timestamp time{};
    std::int64_t left = 0;
    std::int64_t right = 0;
    bool sequence_start = false;
    bool fault = false;
  };
  struct GyroEntry {
    Timestamp time{};
    double rate[3] = {0, 0, 0};  // body frame, scaled
    bool fault = false;
  };
  // Time-ordered, fixed capacity; entry 0 may be the anchor: the newest sample at or before the cursor, kept
  // because it opens the interval of the next one.
  template <typename Entry>
  struct Stream {
    std::array<Entry, kTrackerCapacity> items{};
    std::size_t size = 0;
    Timestamp newest = Timestamp::invalid();
  };

  template <typename Entry>
  [[nodiscard]] Status admit(Stream<Entry>& stream, const Entry& entry) noexcept;
  template <typename Entry>
  void prune(Stream<Entry>& stream) noexcept;
  // Index of the first entry with time >= t, or size.
  template <typename Entry>
  [[nodiscard]] static std::size_t covering(const Stream<Entry>& stream, Timestamp t) noexcept;
  [[nodiscard]] Timestamp next_boundary(Timestamp t_until) const noexcept;
  void fill_wheels(Timestamp end, estimation::RoverInput& u) noexcept;
  void fill_gyro(Timestamp end, estimation::RoverInput& u) noexcept;

  OdometryTrackerConfig config_{};
  Stream<WheelEntry> wheel_{};
  Stream<GyroEntry> gyro_{};
  Timestamp newest_ = Timestamp::invalid();
  Timestamp cursor_ = Timestamp::invalid();
  bool cursor_handed_out_ = false;  // an input ending at the cursor was handed out
  // The last valid values, held while their stream is silent for less than its timeout.
  WheelRates held_wheels_{};
  bool held_wheels_valid_ = false;
  double held_gyro_[3] = {0, 0, 0};
  bool held_gyro_valid_ = false;
  OdometryTrackerCounters counters_{};
};

}  // namespace cairn::odometry
