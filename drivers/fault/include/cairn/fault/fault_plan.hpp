#pragma once
// Fault injection for replay and bench runs: decorators that sit between a HAL device and the flight
// software and break it on purpose, on a schedule and with seeded randomness, so that a run with faults is as
// reproducible as one without. Times in a plan are seconds from the plan's origin (by default the first sample
// the decorator sees), so one plan fits any recording.
#include <array>
#include <cstdint>

#include "cairn/core/splitmix64.hpp"
#include "cairn/core/time.hpp"

namespace cairn::fault {

inline constexpr int kMaxWindows = 4;

struct Window {
  double start_s = 0.0;
  double duration_s = 0.0;  // 0: the window is unused
  [[nodiscard]] constexpr bool contains(double t) const noexcept {
    return duration_s > 0.0 && t >= start_s && t < start_s + duration_s;
  }
};

// A shift of the timestamps (or of the clock) by offset_s during the window: negative jumps backward.
struct TimeJump {
  Window window{};
  double offset_s = 0.0;
};

[[nodiscard]] constexpr bool inside_any(const std::array<Window, kMaxWindows>& windows, double t) noexcept {
  for (const Window& w : windows) {
    if (w.contains(t)) return true;
  }
  return false;
}

[[nodiscard]] constexpr Duration jump_at(const std::array<TimeJump, kMaxWindows>& jumps, double t) noexcept {
  double offset = 0.0;
  for (const TimeJump& j : jumps) {
    if (j.window.contains(t)) offset += j.offset_s;
  }
  return Duration{static_cast<std::int64_t>(offset * 1e9)};
}

// Seeded draws for the fault plans: cairn's SplitMix64 (fsw/core), the same on every platform and compiler.
class FaultRandom {
 public:
  explicit constexpr FaultRandom(std::uint64_t seed = 1) noexcept : rng_{seed} {}
  constexpr std::uint64_t next() noexcept { return rng_.next(); }
  // True with probability p (p <= 0: never, without drawing, so an unused fault leaves the sequence alone).
  constexpr bool chance(double p) noexcept { return p > 0.0 && rng_.uniform() < p; }

 private:
  core::SplitMix64 rng_;
};

// Seconds from an origin that is either set or taken from the first sample seen.
class FaultTimeline {
 public:
  void set_origin(Timestamp origin) noexcept {
    origin_ = origin;
    has_origin_ = true;
  }
  [[nodiscard]] double seconds(Timestamp t) noexcept {
    if (!has_origin_) set_origin(t);
    return (t - origin_).seconds_f();
  }

 private:
  Timestamp origin_{};
  bool has_origin_ = false;
};

}  // namespace cairn::fault
