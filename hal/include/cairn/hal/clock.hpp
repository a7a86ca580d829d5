#pragma once
// Clock: the single source of time for the flight software. On the target it reads CLOCK_MONOTONIC; in replay
// it follows the recording's timeline (fast mode) or wall time (real-time mode).
#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"

namespace cairn::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  [[nodiscard]] virtual Timestamp now() noexcept = 0;
  // Blocks until `deadline` (absolute, on this clock's timeline). A logical clock advances to it at once.
  [[nodiscard]] virtual Status sleep_until(Timestamp deadline) noexcept = 0;
  // The CPU time the calling thread has consumed, when this clock runs on wall time and the platform can tell
  // (CLOCK_THREAD_CPUTIME_ID). The executive puts it beside each task's wall time, so that a task held off the CPU
  // (preempted, stalled by the platform) is told apart from one that computed too long. A logical clock has no
  // CPU time: false.
  [[nodiscard]] virtual bool thread_cpu_time(Duration& out) noexcept {
    (void)out;
    return false;
  }
};

}  // namespace cairn::hal
