#pragma once
// A hal::Clock the test moves by hand: drivers' backoffs, pulse widths and executive frames are then exact and
// instant. sleep_until() jumps to the deadline (a logical clock never waits); a test can make it fail.
#include <cstdint>

#include "cairn/hal/clock.hpp"

namespace cairn::test {

class FakeClock final : public hal::Clock {
 public:
  explicit FakeClock(Timestamp start = Timestamp::from_ns(1'000'000'000)) noexcept : now_(start) {}
  [[nodiscard]] Timestamp now() noexcept override { return now_; }
  [[nodiscard]] Status sleep_until(Timestamp deadline) noexcept override {
    ++sleeps;
    if (!ok(sleep_status)) return sleep_status;
    if (deadline > now_) now_ = deadline;
    return Status::kOk;
  }
  // With `measures_cpu`, the clock reports `cpu` as the thread's CPU time (a wall clock would); otherwise it is
  // logical and has none.
  [[nodiscard]] bool thread_cpu_time(Duration& out) noexcept override {
    if (!measures_cpu) return false;
    out = cpu;
    return true;
  }
  void advance(Duration d) noexcept { now_ += d; }
  void set(Timestamp t) noexcept { now_ = t; }

  Status sleep_status = Status::kOk;  // what sleep_until() returns (a failing clock when not kOk)
  std::uint64_t sleeps = 0;
  bool measures_cpu = false;
  Duration cpu{};

 private:
  Timestamp now_;
};

}  // namespace cairn::test
