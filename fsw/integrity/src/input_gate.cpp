#include "cairn/integrity/input_gate.hpp"

#include <cmath>
#include <numbers>

namespace cairn::integrity {
namespace {

// Passed on as the first sample of a new sequence: the tracker gives no wheel speed for the interval it closes.
void start_sequence(odometry::WheelSample& sample) noexcept {
  sample.first = true;
  sample.left_delta = 0;
  sample.right_delta = 0;
}

}  // namespace

Status InputGate::init(const InputGateConfig& config, const odometry::WheelGeometry& wheels) noexcept {
  if (!(config.max_gyro_rate_radps > 0.0) || !(config.max_wheel_speed_mps > 0.0) || config.rebase_after < 1 ||
      !(wheels.wheel_radius_m > 0.0) || !(wheels.ticks_per_revolution > 0.0) || !(config.max_time_ahead_s >= 0.0) ||
      !(config.max_reorder_s >= 0.0) || !(config.max_time_ahead_s <= 3600.0) || !(config.max_reorder_s <= 3600.0)) {
    return Status::kConfig;
  }
  config_ = config;
  max_ahead_ = Duration::from_seconds(config.max_time_ahead_s);
  max_reorder_ = Duration::from_seconds(config.max_reorder_s);
  newest_gyro_ = Timestamp::invalid();
  metres_per_tick_ = 2.0 * std::numbers::pi * wheels.wheel_radius_m / wheels.ticks_per_revolution;
  have_wheel_ = false;
  resequence_ = false;
  refused_in_a_row_ = 0;
  counters_ = {};
  return Status::kOk;
}

Status InputGate::check_time(Timestamp time, Timestamp now, Timestamp newest) noexcept {
  if (now.valid() && time > now + max_ahead_) {
    ++counters_.time_ahead;
    return Status::kStale;
  }
  if (newest.valid() && time < newest - max_reorder_) {
    ++counters_.time_behind;
    return Status::kStale;
  }
  return Status::kOk;
}

Status InputGate::check(odometry::GyroSample& sample, Timestamp now) noexcept {
  if (const Status t = check_time(sample.time, now, newest_gyro_); !ok(t)) return t;
  for (const double r : sample.rate) {
    if (!std::isfinite(r)) {
      ++counters_.gyro_non_finite;
      return Status::kInvalidInput;
    }
  }
  for (const double r : sample.rate) {
    if (std::abs(r) > config_.max_gyro_rate_radps) {
      ++counters_.gyro_out_of_range;
      return Status::kInvalidInput;
    }
  }
  if (!newest_gyro_.valid() || sample.time > newest_gyro_) newest_gyro_ = sample.time;
  return Status::kOk;
}

Status InputGate::check(odometry::WheelSample& sample, Timestamp now) noexcept {
  if (const Status t = check_time(sample.time, now, have_wheel_ ? last_time_ : Timestamp::invalid()); !ok(t)) {
    // Behind: the stream's times went back. When they pass the reference again, the first newer sample carries
    // the ticks of the whole jump over one period; it must open a new sequence, not close an interval.
    if (have_wheel_ && sample.time < last_time_) resequence_ = true;
    return t;
  }
  // A sample at or before the reference (reordered within max_reorder_s, or a duplicate the tracker will count)
  // is compared over |dt| too, but never becomes the reference: the newest sample stays the one to compare with.
  const bool late = have_wheel_ && sample.time <= last_time_;
  if (resequence_ && !late) {
    // The first sample newer than the reference after a backward jump: its ticks are the jump's, not a speed.
    start_sequence(sample);
    resequence_ = false;
  }
  if (have_wheel_ && !sample.first && sample.time != last_time_) {
    const double dt = std::abs((sample.time - last_time_).seconds_f());
    const double limit = config_.max_wheel_speed_mps * dt;
    const double left = std::abs(static_cast<double>(sample.left_ticks - last_left_)) * metres_per_tick_;
    const double right = std::abs(static_cast<double>(sample.right_ticks - last_right_)) * metres_per_tick_;
    const bool implausible = left > limit || right > limit;
    // A late sample cannot start a new sequence; a newer one refused rebase_after times in a row does.
    if (implausible && (late || ++refused_in_a_row_ < config_.rebase_after)) {
      ++counters_.wheel_out_of_range;
      return Status::kInvalidInput;
    }
    if (implausible) {
      // The totals moved for good: start again from this sample rather than refuse the wheels forever.
      ++counters_.wheel_rebased;
      start_sequence(sample);
    }
  }
  if (late) return Status::kOk;
  refused_in_a_row_ = 0;
  have_wheel_ = true;
  last_time_ = sample.time;
  last_left_ = sample.left_ticks;
  last_right_ = sample.right_ticks;
  return Status::kOk;
}

}  // namespace cairn::integrity
