#pragma once
// Timing and health counters of the executive, as plain values for telemetry (F Prime ActiveRateGroup's
// RgMaxTime / RgCycleSlips, extended with per-task figures and missed ticks).
#include <array>
#include <cstddef>
#include <cstdint>

#include "cairn/core/time.hpp"
#include "cairn/exec/schedule.hpp"

namespace cairn::exec {

struct TaskHealth {
  std::array<char, kTaskNameCapacity> name{};
  std::uint32_t divisor = 1;
  std::uint32_t offset = 0;
  Duration budget{};
  std::uint64_t runs = 0;
  std::uint64_t overruns = 0;  // runs whose execution time exceeded the budget
  std::uint64_t skipped = 0;   // runs that fell in minor frames skipped after a cycle slip
  // Overruns in which the task's own CPU time stayed within the budget: the wall time went to something else
  // (preemption, interrupts, a stalled virtual CPU). Counted only where the clock measures CPU time.
  std::uint64_t off_cpu_overruns = 0;
  Duration last{};
  Duration max{};
  Duration total{};
  // The thread CPU time of the runs, when the clock measures it (Clock::thread_cpu_time); zero otherwise.
  std::uint64_t cpu_runs = 0;
  Duration cpu_max{};
  Duration cpu_total{};
  [[nodiscard]] constexpr Duration mean() const noexcept {
    return runs == 0 ? Duration{} : Duration{total.ns / static_cast<std::int64_t>(runs)};
  }
  [[nodiscard]] constexpr Duration cpu_mean() const noexcept {
    return cpu_runs == 0 ? Duration{} : Duration{cpu_total.ns / static_cast<std::int64_t>(cpu_runs)};
  }
};

struct ExecutiveHealth {
  std::array<TaskHealth, kMaxTasks> tasks{};  // in execution order; the index is the task's telemetry id
  std::size_t task_count = 0;

  std::uint64_t frames = 0;          // minor frames executed
  std::uint64_t major_frames = 0;    // major-frame boundaries crossed
  std::uint64_t cycle_slips = 0;     // frames whose work ran past the next frame's deadline
  std::uint64_t missed_ticks = 0;    // deadlines that passed during slips (those frames were skipped, not burst)
  std::uint64_t total_overruns = 0;  // sum of the per-task overruns
  std::uint64_t total_off_cpu_overruns = 0;  // sum of the per-task off-CPU overruns (a subset of total_overruns)
  std::uint64_t unhealthy_major_frames = 0;  // major frames with an overrun or a slip
  std::uint64_t clock_failures = 0;  // sleep_until reported an error
  std::uint64_t events_dropped = 0;  // events lost because the queue was full

  Duration frame_last{};   // work of the last frame: from its wake-up to the end of its last task
  Duration frame_max{};
  Duration frame_total{};
  Duration wake_latency_max{};  // how late a frame started after its deadline

  bool last_major_healthy = false;  // every task met its budget and no slip in the last complete major frame
  bool heartbeat_level = false;
  std::uint64_t heartbeat_toggles = 0;
  std::uint64_t heartbeat_write_failures = 0;

  [[nodiscard]] constexpr Duration frame_mean() const noexcept {
    return frames == 0 ? Duration{} : Duration{frame_total.ns / static_cast<std::int64_t>(frames)};
  }
};

}  // namespace cairn::exec
