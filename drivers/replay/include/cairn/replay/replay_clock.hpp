#pragma once
// hal::Clock on a recording's timeline.
//  - kFast: logical time. It starts at the recording's first timestamp and moves only when sleep_until()
//    jumps it forward, at once. Deterministic: two runs of one recording see identical times.
//  - kRealTime: wall time (CLOCK_MONOTONIC) offset onto the recording's timeline, optionally sped up;
//    sleep_until() sleeps with clock_nanosleep(TIMER_ABSTIME).
#include <cstdint>

#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/hal/clock.hpp"

namespace cairn::replay {

enum class ReplayClockMode : std::uint8_t { kFast, kRealTime };

class ReplayClock final : public hal::Clock {
 public:
  // `speed` (real-time mode only) is recording seconds per wall second, > 0.
  ReplayClock(ReplayClockMode mode, Timestamp start, double speed = 1.0) noexcept;

  [[nodiscard]] Timestamp now() noexcept override;
  [[nodiscard]] Status sleep_until(Timestamp deadline) noexcept override;
  // Real-time mode runs on the wall: the thread's CPU time. Fast mode is logical: none.
  [[nodiscard]] bool thread_cpu_time(Duration& out) noexcept override;

  // Restarts at `start` (a loop of the recording); in real-time mode the wall anchor is taken again.
  void restart(Timestamp start) noexcept;
  [[nodiscard]] ReplayClockMode mode() const noexcept { return mode_; }

 private:
  ReplayClockMode mode_;
  double speed_;
  Timestamp start_{};
  Timestamp logical_{};      // kFast
  Timestamp wall_anchor_{};  // kRealTime: CLOCK_MONOTONIC when the timeline was at start_
};

}  // namespace cairn::replay
