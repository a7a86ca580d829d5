#include "cairn/clock/monotonic_clock.hpp"

#include <cerrno>
#include <ctime>

namespace cairn::clock {

Timestamp monotonic_now() noexcept {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return Timestamp::from_ns(static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec);
}

Status monotonic_sleep_until(Timestamp deadline) noexcept {
  if (deadline.ns < 0) return Status::kOk;
  timespec t{};
  t.tv_sec = static_cast<time_t>(deadline.ns / 1'000'000'000);
  t.tv_nsec = static_cast<long>(deadline.ns % 1'000'000'000);
  // Bounded in practice: each retry follows a signal, and the deadline is absolute.
  for (;;) {
    const int rc = ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr);
    if (rc == 0) return Status::kOk;
    if (rc != EINTR) return Status::kIoError;
  }
}

bool thread_cpu_now(Duration& out) noexcept {
  timespec t{};
  if (::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t) != 0) return false;
  out = Duration::nanoseconds(static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec);
  return true;
}

Timestamp MonotonicClock::now() noexcept { return monotonic_now(); }

bool MonotonicClock::thread_cpu_time(Duration& out) noexcept { return thread_cpu_now(out); }

Status MonotonicClock::sleep_until(Timestamp deadline) noexcept { return monotonic_sleep_until(deadline); }

}  // namespace cairn::clock
