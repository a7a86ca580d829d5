#include "cairn/integrity/input_gate.hpp"

#include <cmath>
#include <numbers>

namespace cairn::integrity {

Status InputGate::init(const InputGateConfig& config, const odometry::WheelGeometry& wheels) noexcept {
  if (!(config.max_gyro_rate_radps > 0.0) || !(config.max_wheel_speed_mps > 0.0) || config.rebase_after < 1 ||
      !(wheels.wheel_radius_m > 0.0) || !(wheels.ticks_per_revolution > 0.0)) {
    return Status::kConfig;
  }
  config_ = config;
  metres_per_tick_ = 2.0 * std::numbers::pi * wheels.wheel_radius_m / wheels.ticks_per_revolution;
  have_wheel_ = false;
  refused_in_a_row_ = 0;
  counters_ = {};
  return Status::kOk;
}

Status InputGate::check(odometry::GyroSample& sample) noexcept {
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
  return Status::kOk;
}

Status InputGate::check(odometry::WheelSample& sample) noexcept {
  const bool comparable = have_wheel_ && !sample.first && sample.time > last_time_;
  if (comparable) {
    const double dt = (sample.time - last_time_).seconds_f();
    const double limit = config_.max_wheel_speed_mps * dt;
    const double left = std::abs(static_cast<double>(sample.left_ticks - last_left_)) * metres_per_tick_;
    const double right = std::abs(static_cast<double>(sample.right_ticks - last_right_)) * metres_per_tick_;
    if (left > limit || right > limit) {
      if (++refused_in_a_row_ < config_.rebase_after) {
        ++counters_.wheel_out_of_range;
        return Status::kInvalidInput;
      }
      // The totals moved for good: start again from this sample rather than refuse the wheels forever.
      ++counters_.wheel_rebased;
      sample.first = true;
      sample.left_delta = 0;
      sample.right_delta = 0;
    }
  }
  refused_in_a_row_ = 0;
  have_wheel_ = true;
  last_time_ = sample.time;
  last_left_ = sample.left_ticks;
  last_right_ = sample.right_ticks;
  return Status::kOk;
}

}  // namespace cairn::integrity
