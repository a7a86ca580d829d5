#include "cairn/odometry/odometry_tracker.hpp"

#include <cmath>
#include <numbers>

namespace cairn::odometry {
namespace {

[[nodiscard]] bool finite3(const double* v) noexcept {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

}  // namespace

WheelRates wheel_rates(std::int64_t left_ticks, std::int64_t right_ticks, double dt, const WheelGeometry& g) noexcept {
  const double metres_per_tick = 2.0 * std::numbers::pi * g.wheel_radius_m / g.ticks_per_revolution;
  const double v_left = static_cast<double>(left_ticks) * metres_per_tick / dt;
  const double v_right = static_cast<double>(right_ticks) * metres_per_tick / dt;
  return {0.5 * (v_left + v_right), (v_right - v_left) / g.track_width_m};
}

Status OdometryTracker::init(const OdometryTrackerConfig& config) noexcept {
  const WheelGeometry& w = config.wheels;
  if (!(w.wheel_radius_m > 0.0) || !(w.track_width_m > 0.0) || !(w.ticks_per_revolution > 0.0) ||
      !std::isfinite(w.wheel_radius_m) || !std::isfinite(w.track_width_m) || !std::isfinite(w.ticks_per_revolution)) {
    return Status::kConfig;
  }
  if (!(config.gyro.scale > 0.0) || !std::isfinite(config.gyro.scale)) return Status::kConfig;
  for (double m : config.gyro.body_from_sensor) {
    if (!std::isfinite(m)) return Status::kConfig;
  }
  if (config.fusion_horizon.ns < 0 || config.wheel_timeout.ns <= 0 || config.gyro_timeout.ns <= 0) {
    return Status::kConfig;
  }
  config_ = config;
  counters_ = {};
  reset();
  return Status::kOk;
}

void OdometryTracker::reset(Timestamp start) noexcept {
  wheel_.size = 0;
  wheel_.newest = Timestamp::invalid();
  gyro_.size = 0;
  gyro_.newest = Timestamp::invalid();
  newest_ = Timestamp::invalid();
  cursor_ = start;
  cursor_handed_out_ = false;
  held_wheels_ = {};
  held_wheels_valid_ = false;
  held_gyro_[0] = held_gyro_[1] = held_gyro_[2] = 0.0;
  held_gyro_valid_ = false;
}

template <typename Entry>
Status OdometryTracker::admit(Stream<Entry>& s, const Entry& e) noexcept {
  const Timestamp t = e.time;
  // A sample at the cursor is late only once an input ending there was handed out (a given start is not one).
  const bool consumed = cursor_.valid() && (t < cursor_ || (t == cursor_ && cursor_handed_out_));
  if (consumed || (newest_.valid() && t < newest_ - config_.fusion_horizon)) {
    ++counters_.late_dropped;
    return Status::kStale;
  }
  // Find the slot from the newest end: in the normal case the sample is the newest and this loop is empty.
  std::size_t pos = s.size;
  while (pos > 0 && s.items[pos - 1].time > t) --pos;
  if (pos > 0 && s.items[pos - 1].time == t) {
    ++counters_.duplicates;
    return Status::kInvalidInput;
  }
  if (s.size == s.items.size()) {
    ++counters_.overflow;
    return Status::kFull;
  }
  for (std::size_t i = s.size; i > pos; --i) s.items[i] = s.items[i - 1];
  s.items[pos] = e;
  ++s.size;
  if (pos + 1 < s.size) ++counters_.late_inserted;
  if (!s.newest.valid() || t > s.newest) s.newest = t;
  if (!newest_.valid() || t > newest_) newest_ = t;
  return Status::kOk;
}

Status OdometryTracker::push(const WheelSample& sample) noexcept {
  if (!sample.time.valid()) {
    ++counters_.invalid;
    return Status::kInvalidInput;
  }
  WheelEntry e;
  e.time = sample.time;
  e.left = sample.left_ticks;
  e.right = sample.right_ticks;
  e.sequence_start = sample.first;
  e.fault = sample.left_fault || sample.right_fault;
  const Status s = admit(wheel_, e);
  if (ok(s)) ++counters_.wheel_accepted;
  return s;
}

Status OdometryTracker::push(const GyroSample& sample) noexcept {
  if (!sample.time.valid() || !finite3(sample.rate.data())) {
    ++counters_.invalid;
    return Status::kInvalidInput;
  }
  GyroEntry e;
  e.time = sample.time;
  const auto& m = config_.gyro.body_from_sensor;
  for (int r = 0; r < 3; ++r) {
    e.rate[r] = config_.gyro.scale * (m[static_cast<std::size_t>(3 * r)] * sample.rate[0] +
                                      m[static_cast<std::size_t>(3 * r + 1)] * sample.rate[1] +
                                      m[static_cast<std::size_t>(3 * r + 2)] * sample.rate[2]);
  }
  e.fault = sample.fault || sample.saturated;
  const Status s = admit(gyro_, e);
  if (ok(s)) ++counters_.gyro_accepted;
  return s;
}

template <typename Entry>
std::size_t OdometryTracker::covering(const Stream<Entry>& s, Timestamp t) noexcept {
  std::size_t i = 0;
  while (i < s.size && s.items[i].time < t) ++i;
  return i;
}

template <typename Entry>
void OdometryTracker::prune(Stream<Entry>& s) noexcept {
  // Keep the newest entry at or before the cursor: it opens the interval of the entry after it.
  std::size_t drop = 0;
  while (drop + 1 < s.size && s.items[drop + 1].time <= cursor_) ++drop;
  if (drop == 0) return;
  for (std::size_t i = drop; i < s.size; ++i) s.items[i - drop] = s.items[i];
  s.size -= drop;
}

Timestamp OdometryTracker::next_boundary(Timestamp t_until) const noexcept {
  Timestamp b = t_until;
  const auto consider = [&](Timestamp t) {
    if (t.valid() && t > cursor_ && t < b) b = t;
  };
  // Each stream cuts at its next sample, and where the value held from its previous sample times out.
  const auto cut = [&](const auto& stream, Duration timeout) {
    const std::size_t k = covering(stream, cursor_ + Duration::nanoseconds(1));
    if (k < stream.size) consider(stream.items[k].time);
    if (k > 0) consider(stream.items[k - 1].time + timeout);
  };
  cut(wheel_, config_.wheel_timeout);
  cut(gyro_, config_.gyro_timeout);
  return b;
}

void OdometryTracker::fill_wheels(Timestamp end, estimation::RoverInput& u) noexcept {
  u.forward_speed = 0.0;
  u.wheel_yaw_rate = 0.0;
  u.wheels_valid = false;
  if (!config_.use_wheels) return;
  const std::size_t k = covering(wheel_, end);
  const WheelEntry* prev = k > 0 ? &wheel_.items[k - 1] : nullptr;
  bool usable = false;
  if (k < wheel_.size && prev != nullptr) {
    const WheelEntry& cur = wheel_.items[k];
    // A fault or a restarted sequence says the ticks of this interval mean nothing: no hold either.
    if (cur.fault || cur.sequence_start) {
      held_wheels_valid_ = false;
      return;
    }
    const Duration gap = cur.time - prev->time;
    if (gap <= config_.wheel_timeout) {
      held_wheels_ = wheel_rates(cur.left - prev->left, cur.right - prev->right, gap.seconds_f(), config_.wheels);
      usable = true;
    }
  }
  // No usable sample closes this piece (silence, a gap, a fault): what the previous interval said still holds
  // until the timeout, as it would have for an estimator running without delay.
  if (!usable) usable = held_wheels_valid_ && prev != nullptr && end - prev->time <= config_.wheel_timeout;
  held_wheels_valid_ = usable;
  if (!usable) return;
  u.forward_speed = held_wheels_.forward_speed;
  u.wheel_yaw_rate = held_wheels_.yaw_rate;
  u.wheels_valid = true;
}

void OdometryTracker::fill_gyro(Timestamp end, estimation::RoverInput& u) noexcept {
  u.gyro = Eigen::Vector3d::Zero();
  u.gyro_valid = false;
  if (!config_.use_gyro) return;
  const std::size_t k = covering(gyro_, end);
  const GyroEntry* prev = k > 0 ? &gyro_.items[k - 1] : nullptr;
  bool usable = false;
  if (k < gyro_.size) {
    const GyroEntry& cur = gyro_.items[k];
    const Timestamp opens = prev != nullptr ? prev->time : cursor_;
    if (cur.fault) {
      held_gyro_valid_ = false;
      return;
    }
    if (cur.time - opens <= config_.gyro_timeout) {
      for (int i = 0; i < 3; ++i) held_gyro_[i] = cur.rate[i];
      usable = true;
    }
  }
  if (!usable) usable = held_gyro_valid_ && prev != nullptr && end - prev->time <= config_.gyro_timeout;
  held_gyro_valid_ = usable;
  if (!usable) return;
  u.gyro = Eigen::Vector3d(held_gyro_[0], held_gyro_[1], held_gyro_[2]);
  u.gyro_valid = true;
}

Timestamp OdometryTracker::newest_sample_at_or_before(Timestamp t) const noexcept {
  if (!t.valid()) return Timestamp::invalid();
  Timestamp best = Timestamp::invalid();
  const auto consider = [&](Timestamp candidate) {
    if (!best.valid() || candidate > best) best = candidate;
  };
  const std::size_t w = covering(wheel_, t);
  if (w < wheel_.size && wheel_.items[w].time == t) consider(t);
  else if (w > 0) consider(wheel_.items[w - 1].time);
  const std::size_t g = covering(gyro_, t);
  if (g < gyro_.size && gyro_.items[g].time == t) consider(t);
  else if (g > 0) consider(gyro_.items[g - 1].time);
  return best;
}

Status OdometryTracker::next_input(Timestamp t_until, estimation::RoverInput& u, Timestamp& t_end) noexcept {
  if (!cursor_.valid()) {
    // No start given: the timeline starts at the first sample (there is nothing to say about before it).
    Timestamp first = Timestamp::invalid();
    if (wheel_.size > 0) first = wheel_.items[0].time;
    if (gyro_.size > 0 && (!first.valid() || gyro_.items[0].time < first)) first = gyro_.items[0].time;
    if (!first.valid()) return Status::kEmpty;
    cursor_ = first;
  }
  if (!t_until.valid() || t_until <= cursor_) return Status::kEmpty;
  const Timestamp end = next_boundary(t_until);
  fill_wheels(end, u);
  fill_gyro(end, u);
  ++counters_.inputs;
  if (config_.use_wheels && !u.wheels_valid) ++counters_.wheel_timeouts;
  if (config_.use_gyro && !u.gyro_valid) ++counters_.gyro_timeouts;
  cursor_ = end;
  cursor_handed_out_ = true;
  t_end = end;
  prune(wheel_);
  prune(gyro_);
  return Status::kOk;
}

}  // namespace cairn::odometry
