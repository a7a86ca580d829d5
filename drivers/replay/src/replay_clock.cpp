#include "cairn/replay/replay_clock.hpp"

#include "cairn/clock/monotonic_clock.hpp"

namespace cairn::replay {

ReplayClock::ReplayClock(ReplayClockMode mode, Timestamp start, double speed) noexcept
    : mode_(mode), speed_(speed > 0.0 ? speed : 1.0) {
  restart(start);
}

void ReplayClock::restart(Timestamp start) noexcept {
  start_ = start;
  logical_ = start;
  wall_anchor_ = clock::monotonic_now();
}

Timestamp ReplayClock::now() noexcept {
  if (mode_ == ReplayClockMode::kFast) return logical_;
  const Duration wall = clock::monotonic_now() - wall_anchor_;
  return start_ + Duration::nanoseconds(static_cast<std::int64_t>(static_cast<double>(wall.ns) * speed_));
}

bool ReplayClock::thread_cpu_time(Duration& out) noexcept {
  return mode_ == ReplayClockMode::kRealTime && clock::thread_cpu_now(out);
}

Status ReplayClock::sleep_until(Timestamp deadline) noexcept {
  if (mode_ == ReplayClockMode::kFast) {
    if (deadline > logical_) logical_ = deadline;  // never backwards: the timeline is monotonic
    return Status::kOk;
  }
  const Duration ahead = deadline - start_;
  const Timestamp wall_deadline =
      wall_anchor_ + Duration::nanoseconds(static_cast<std::int64_t>(static_cast<double>(ahead.ns) / speed_));
  return clock::monotonic_sleep_until(wall_deadline);
}

}  // namespace cairn::replay
