#pragma once
// hal::Clock on CLOCK_MONOTONIC: the flight clock of the target (ARCHITECTURE.md, "Time"). CAN kernel
// timestamps (drivers/socketcan) and V4L2 buffer times are shifted or stamped onto this same timeline.
#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/hal/clock.hpp"

namespace cairn::clock {

class MonotonicClock final : public hal::Clock {
 public:
  [[nodiscard]] Timestamp now() noexcept override;
  // clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME): no drift from the time spent computing the deadline, and
  // resumed after a signal. A deadline in the past returns at once.
  [[nodiscard]] Status sleep_until(Timestamp deadline) noexcept override;
  [[nodiscard]] bool thread_cpu_time(Duration& out) noexcept override;
};

// The raw readings, for code that needs time without a Clock object (e.g. a real-time replay clock).
[[nodiscard]] Timestamp monotonic_now() noexcept;
[[nodiscard]] Status monotonic_sleep_until(Timestamp deadline) noexcept;
// CLOCK_THREAD_CPUTIME_ID of the calling thread; false when the platform refuses it.
[[nodiscard]] bool thread_cpu_now(Duration& out) noexcept;

}  // namespace cairn::clock
