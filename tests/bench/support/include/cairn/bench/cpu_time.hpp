#pragma once
// The benches' clock: thread CPU time, not wall time. The development host is shared by many processes, and CPU
// time is the figure a dedicated core would see (up to cache and memory-bandwidth contention, which it still
// includes).
#include <algorithm>

namespace cairn::bench {

// CLOCK_THREAD_CPUTIME_ID in ms.
[[nodiscard]] double thread_cpu_ms() noexcept;

// The minimum thread CPU time of `f` over `reps` calls (the host is shared: the minimum is the least disturbed).
template <typename F>
[[nodiscard]] double min_thread_cpu_ms(int reps, F&& f) {
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const double t0 = thread_cpu_ms();
    f();
    best = std::min(best, thread_cpu_ms() - t0);
  }
  return best;
}

}  // namespace cairn::bench
