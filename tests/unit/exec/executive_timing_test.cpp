// Timing: absolute deadlines, overruns, cycle slips, missed ticks, logical-time replay, stop flag, no heap
// (requirements EXEC-05..11).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <vector>

#include "cairn/exec/executive.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "fakes.hpp"

namespace cairn::exec {
namespace {

using test::FakeClock;
using test::RecordingTask;

constexpr Duration kMinor = Duration::milliseconds(10);

ExecutiveConfig config(std::uint32_t n) {
  ExecutiveConfig c;
  c.minor_frame = kMinor;
  c.minor_frames_per_major = n;
  return c;
}

TaskSpec spec(const char* name, Duration budget, std::uint32_t divisor = 1, std::uint32_t offset = 0) {
  TaskSpec s;
  s.name = name;
  s.budget = budget;
  s.divisor = divisor;
  s.offset = offset;
  return s;
}

TEST(ExecutiveTiming, FramesStartAtAbsoluteDeadlinesWithoutDrift) {
  FakeClock clock(Timestamp::from_ns(5'000'000'123));
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  // 3.3 ms of work per frame: a relative sleep of 10 ms after the work would drift by 3.3 ms per frame.
  RecordingTask task(clock, Duration::microseconds(3300));
  ASSERT_EQ(exec.add_task(spec("work", Duration::milliseconds(5)), task), Status::kOk);
  const Timestamp t0 = clock.now();
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(50), Status::kOk);
  ASSERT_EQ(task.runs.size(), 50u);
  for (const auto& run : task.runs) {
    EXPECT_EQ(run.deadline, t0 + kMinor * static_cast<std::int64_t>(run.tick));
    EXPECT_EQ(run.frame_start, run.deadline);
  }
  EXPECT_EQ(exec.health().cycle_slips, 0u);
  EXPECT_EQ(exec.health().total_overruns, 0u);
  EXPECT_EQ(exec.health().tasks[0].max, Duration::microseconds(3300));
  EXPECT_EQ(exec.health().frame_max, Duration::microseconds(3300));
}

TEST(ExecutiveTiming, ATaskOverItsBudgetIsCountedAsAnOverrunOfThatTaskOnly) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  RecordingTask fast(clock, Duration::microseconds(500));
  RecordingTask slow(clock, Duration::microseconds(1000));
  slow.extra_at_tick = 4;
  slow.extra = Duration::microseconds(1500);  // 2.5 ms against a 2 ms budget, still inside the 10 ms frame
  ASSERT_EQ(exec.add_task(spec("fast", Duration::milliseconds(1)), fast), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("slow", Duration::milliseconds(2)), slow), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(10), Status::kOk);
  const auto& h = exec.health();
  EXPECT_EQ(h.tasks[0].overruns, 0u);
  EXPECT_EQ(h.tasks[1].overruns, 1u);
  EXPECT_EQ(h.total_overruns, 1u);
  EXPECT_EQ(h.cycle_slips, 0u);
  EXPECT_EQ(h.tasks[1].max, Duration::microseconds(2500));
  // mean = (9 * 1.0 ms + 2.5 ms) / 10
  EXPECT_EQ(h.tasks[1].mean(), Duration::microseconds(1150));
  EXPECT_EQ(h.tasks[0].mean(), Duration::microseconds(500));
  EXPECT_EQ(h.frame_max, Duration::microseconds(3000));
  EXPECT_EQ(h.frame_mean(), Duration::microseconds(1650));
}

TEST(ExecutiveTiming, WorkEndingExactlyOnTheNextDeadlineIsNotASlip) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  RecordingTask task(clock, kMinor);
  TaskSpec s = spec("full", kMinor);
  ASSERT_EQ(exec.add_task(s, task), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(5), Status::kOk);
  EXPECT_EQ(exec.health().cycle_slips, 0u);
  EXPECT_EQ(exec.health().missed_ticks, 0u);
  EXPECT_EQ(exec.next_tick(), 5u);
}

TEST(ExecutiveTiming, ASlipCountsThePassedDeadlinesAndResynchronisesInsteadOfBursting) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  RecordingTask every(clock, Duration::milliseconds(1));
  every.extra_at_tick = 3;
  every.extra = Duration::milliseconds(24);  // 25 ms of work in frame 3: ends 15 ms after deadline 4
  RecordingTask odd(clock, Duration::microseconds(100));
  ASSERT_EQ(exec.add_task(spec("every", Duration::milliseconds(2)), every), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("odd", Duration::milliseconds(1), 2, 1), odd), Status::kOk);
  const Timestamp t0 = clock.now();
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(7), Status::kOk);  // frames 0, 1, 2, 3, 6, 7, 8
  const auto& h = exec.health();
  EXPECT_EQ(h.cycle_slips, 1u);
  EXPECT_EQ(h.missed_ticks, 2u);  // deadlines 4 and 5 passed during frame 3's work
  EXPECT_EQ(h.tasks[0].overruns, 1u);
  EXPECT_EQ(h.tasks[0].skipped, 2u);  // frames 4 and 5
  EXPECT_EQ(h.tasks[1].skipped, 1u);  // frame 5
  std::vector<std::uint64_t> ticks;
  for (const auto& r : every.runs) ticks.push_back(r.tick);
  EXPECT_EQ(ticks, (std::vector<std::uint64_t>{0, 1, 2, 3, 6, 7, 8}));
  // The frame after the slip starts on its own deadline (6), not at once (no burst through 4 and 5).
  EXPECT_EQ(every.runs[4].frame_start, t0 + kMinor * 6);
  EXPECT_EQ(every.runs[5].frame_start, t0 + kMinor * 7);
  EXPECT_EQ(exec.next_tick(), 9u);
}

TEST(ExecutiveTiming, ALongStallCountsEveryMissedTick) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(100)), Status::kOk);
  RecordingTask task(clock, Duration::microseconds(10));
  task.extra_at_tick = 1;
  task.extra = Duration::milliseconds(95);  // frame 1 ends at deadline 1 + 95.01 ms: deadlines 2..10 passed
  ASSERT_EQ(exec.add_task(spec("t", Duration::milliseconds(1)), task), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(3), Status::kOk);
  EXPECT_EQ(exec.health().cycle_slips, 1u);
  EXPECT_EQ(exec.health().missed_ticks, 9u);
  ASSERT_EQ(task.runs.size(), 3u);
  EXPECT_EQ(task.runs[2].tick, 11u);
}

TEST(ExecutiveTiming, SlipsAndOverrunsAreQueuedAsEventsWithTheirFigures) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  RecordingTask task(clock, Duration::milliseconds(1));
  task.extra_at_tick = 2;
  task.extra = Duration::milliseconds(14);  // 15 ms against a 2 ms budget: overrun and slip
  ASSERT_EQ(exec.add_task(spec("t", Duration::milliseconds(2)), task), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(4), Status::kOk);
  ExecutiveEvent e;
  ASSERT_TRUE(exec.pop_event(e));
  EXPECT_EQ(e.kind, ExecutiveEventKind::kTaskOverrun);
  EXPECT_EQ(e.tick, 2u);
  EXPECT_EQ(e.task, 0u);
  EXPECT_EQ(e.measured, Duration::milliseconds(15));
  EXPECT_EQ(e.limit, Duration::milliseconds(2));
  ASSERT_TRUE(exec.pop_event(e));
  EXPECT_EQ(e.kind, ExecutiveEventKind::kCycleSlip);
  EXPECT_EQ(e.tick, 2u);
  EXPECT_EQ(e.missed, 1u);
  EXPECT_EQ(e.measured, Duration::milliseconds(15));
  EXPECT_FALSE(exec.pop_event(e));
}

TEST(ExecutiveTiming, AnOverrunWithinItsCpuBudgetIsCountedAsOffCpu) {
  // Tick 1: 3 ms of wall but 0.4 ms of CPU (the thread was held off the CPU). Tick 2: 3 ms of both (the task
  // computed too long). Both are overruns of the 2 ms budget; only the first is off-CPU.
  class SplitTask final : public Task {
   public:
    explicit SplitTask(FakeClock& c) noexcept : clock_(c) {}
    void run(const TickContext& t) noexcept override {
      const Duration wall = t.tick == 1 || t.tick == 2 ? Duration::milliseconds(3) : Duration::microseconds(500);
      const Duration cpu = t.tick == 1 ? Duration::microseconds(400) : wall;
      clock_.advance(wall);
      clock_.cpu += cpu;
    }

   private:
    FakeClock& clock_;
  };
  FakeClock clock;
  clock.measures_cpu = true;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  SplitTask task(clock);
  ASSERT_EQ(exec.add_task(spec("t", Duration::milliseconds(2)), task), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(5), Status::kOk);
  const TaskHealth& h = exec.health().tasks[0];
  EXPECT_EQ(h.overruns, 2u);
  EXPECT_EQ(h.off_cpu_overruns, 1u);
  EXPECT_EQ(exec.health().total_off_cpu_overruns, 1u);
  EXPECT_EQ(h.cpu_runs, 5u);
  EXPECT_EQ(h.max, Duration::milliseconds(3));
  EXPECT_EQ(h.cpu_max, Duration::milliseconds(3));
  EXPECT_EQ(h.cpu_total, Duration::microseconds(400 + 3000 + 3 * 500));
  ExecutiveEvent e;
  ASSERT_TRUE(exec.pop_event(e));
  EXPECT_EQ(e.tick, 1u);
  EXPECT_EQ(e.measured, Duration::milliseconds(3));
  EXPECT_EQ(e.cpu, Duration::microseconds(400));
  ASSERT_TRUE(exec.pop_event(e));
  EXPECT_EQ(e.tick, 2u);
  EXPECT_EQ(e.cpu, Duration::milliseconds(3));

  // A logical clock has no CPU time: every overrun counts as the task's own, and the event says "not measured".
  FakeClock logical;
  Executive plain(logical);
  ASSERT_EQ(plain.configure(config(10)), Status::kOk);
  RecordingTask slow(logical, Duration::milliseconds(3));
  ASSERT_EQ(plain.add_task(spec("t", Duration::milliseconds(2)), slow), Status::kOk);
  ASSERT_EQ(plain.start(), Status::kOk);
  ASSERT_EQ(plain.run_for(2), Status::kOk);
  EXPECT_EQ(plain.health().tasks[0].overruns, 2u);
  EXPECT_EQ(plain.health().tasks[0].off_cpu_overruns, 0u);
  EXPECT_EQ(plain.health().tasks[0].cpu_runs, 0u);
  ASSERT_TRUE(plain.pop_event(e));
  EXPECT_LT(e.cpu.ns, 0);
}

TEST(ExecutiveTiming, AFullEventQueueDropsAndCountsNewEvents) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(100)), Status::kOk);
  RecordingTask task(clock, Duration::milliseconds(3));  // every run overruns its 2 ms budget, no slip
  ASSERT_EQ(exec.add_task(spec("t", Duration::milliseconds(2)), task), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(kEventQueueCapacity + 8), Status::kOk);
  EXPECT_EQ(exec.pending_events(), kEventQueueCapacity);
  EXPECT_EQ(exec.health().events_dropped, 8u);
  ExecutiveEvent e;
  ASSERT_TRUE(exec.pop_event(e));
  EXPECT_EQ(e.tick, 0u) << "the oldest event comes out first";
}

TEST(ExecutiveTiming, LateWakeUpIsMeasuredAndCanCauseASlip) {
  // A clock whose sleep_until overshoots (a preempted thread): the executive measures the latency and counts the
  // slip it causes even though the tasks were within budget.
  class LateClock final : public hal::Clock {
   public:
    Timestamp now() noexcept override { return now_; }
    Status sleep_until(Timestamp d) noexcept override {
      now_ = (d > now_ ? d : now_) + (calls++ == 2 ? Duration::milliseconds(12) : Duration::microseconds(50));
      return Status::kOk;
    }
    Timestamp now_{};
    int calls = 0;
  } clock;
  class Idle final : public Task {
   public:
    void run(const TickContext&) noexcept override {}
  } idle;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("idle", Duration::milliseconds(1)), idle), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(5), Status::kOk);
  EXPECT_EQ(exec.health().wake_latency_max, Duration::milliseconds(12));
  EXPECT_EQ(exec.health().cycle_slips, 1u);
  EXPECT_EQ(exec.health().missed_ticks, 1u);
  EXPECT_EQ(exec.health().total_overruns, 0u);
}

// Deterministic pseudo-random work, so that replays have overruns and slips to reproduce.
class JitterTask final : public Task {
 public:
  JitterTask(FakeClock& clock, std::uint32_t seed) : clock_(clock), state_(seed) {}
  void run(const TickContext& context) noexcept override {
    state_ = state_ * 1664525u + 1013904223u;  // Numerical Recipes LCG
    const std::int64_t us = 200 + static_cast<std::int64_t>(state_ >> 20) % 4000;  // 0.2..4.2 ms
    trace_hash = trace_hash * 31 + static_cast<std::uint64_t>(context.frame_start.ns) + context.tick;
    clock_.advance(Duration::microseconds(us) + (context.tick % 97 == 50 ? Duration::milliseconds(14) : Duration{}));
  }
  std::uint64_t trace_hash = 0;

 private:
  FakeClock& clock_;
  std::uint32_t state_;
};

struct ReplayOutcome {
  ExecutiveHealth health;
  std::uint64_t hash_a;
  std::uint64_t hash_b;
};

ReplayOutcome replay_once(Timestamp recording_start, std::uint64_t frames) {
  FakeClock clock(recording_start);
  Executive exec(clock);
  JitterTask a(clock, 7), b(clock, 11);
  EXPECT_EQ(exec.configure(config(20)), Status::kOk);
  EXPECT_EQ(exec.add_task(spec("a", Duration::milliseconds(3)), a), Status::kOk);
  EXPECT_EQ(exec.add_task(spec("b", Duration::milliseconds(4), 2, 1), b), Status::kOk);
  EXPECT_EQ(exec.start(), Status::kOk);
  EXPECT_EQ(exec.run_for(frames), Status::kOk);
  return {exec.health(), a.trace_hash, b.trace_hash};
}

TEST(ExecutiveTiming, LogicalTimeReplayIsDeterministicAndNeverWaitsInWallTime) {
  const Timestamp start = Timestamp::from_ns(1'702'000'000'123'456'789);  // a recording's epoch-based timeline
  constexpr std::uint64_t kFrames = 2000;  // 20 s of logical time
  const auto wall0 = std::chrono::steady_clock::now();
  const ReplayOutcome first = replay_once(start, kFrames);
  const ReplayOutcome second = replay_once(start, kFrames);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  EXPECT_LT(wall_s, 2.0) << "two 20 s logical replays must not sleep in wall time";
  // The run has faults to reproduce, else the comparison below proves little.
  EXPECT_GT(first.health.total_overruns, 0u);
  EXPECT_GT(first.health.cycle_slips, 0u);
  EXPECT_EQ(first.hash_a, second.hash_a);
  EXPECT_EQ(first.hash_b, second.hash_b);
  const auto& x = first.health;
  const auto& y = second.health;
  EXPECT_EQ(x.frames, y.frames);
  EXPECT_EQ(x.cycle_slips, y.cycle_slips);
  EXPECT_EQ(x.missed_ticks, y.missed_ticks);
  EXPECT_EQ(x.total_overruns, y.total_overruns);
  EXPECT_EQ(x.frame_total, y.frame_total);
  EXPECT_EQ(x.frame_max, y.frame_max);
  for (std::size_t i = 0; i < x.task_count; ++i) {
    EXPECT_EQ(x.tasks[i].runs, y.tasks[i].runs);
    EXPECT_EQ(x.tasks[i].overruns, y.tasks[i].overruns);
    EXPECT_EQ(x.tasks[i].skipped, y.tasks[i].skipped);
    EXPECT_EQ(x.tasks[i].total, y.tasks[i].total);
    EXPECT_EQ(x.tasks[i].max, y.tasks[i].max);
  }
}

TEST(ExecutiveTiming, StopRequestEndsRunAfterTheCurrentFrame) {
  FakeClock clock;
  Executive exec(clock);
  class Stopper final : public Task {
   public:
    explicit Stopper(Executive& e) : exec_(e) {}
    void run(const TickContext& c) noexcept override {
      ++runs;
      if (c.tick == 7) exec_.request_stop();
    }
    int runs = 0;

   private:
    Executive& exec_;
  } stopper(exec);
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("stopper", Duration::milliseconds(1)), stopper), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  EXPECT_EQ(exec.run(), Status::kOk);
  EXPECT_EQ(stopper.runs, 8);
  EXPECT_TRUE(exec.stop_requested());
  EXPECT_EQ(exec.run_for(5), Status::kOk);
  EXPECT_EQ(stopper.runs, 8);
}

TEST(ExecutiveTiming, AFailingClockEndsTheRunWithoutRunningTheFrame) {
  FakeClock clock;
  Executive exec(clock);
  RecordingTask task(clock, Duration::microseconds(10));
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("t", Duration::milliseconds(1)), task), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.run_for(3), Status::kOk);
  clock.sleep_status = Status::kEmpty;  // e.g. a replay clock at the end of its recording
  EXPECT_EQ(exec.run(), Status::kEmpty);
  EXPECT_EQ(task.runs.size(), 3u);
  EXPECT_EQ(exec.health().clock_failures, 1u);
}

TEST(ExecutiveTiming, StepDoesNotTouchTheHeap) {
  if (!cairn::test::alloc_guard_active()) GTEST_SKIP() << "allocation guard not active in this build";
  FakeClock clock;
  Executive exec(clock);
  JitterTask a(clock, 3);
  RecordingTask b(clock, Duration::microseconds(100));
  ASSERT_EQ(exec.configure(config(10)), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("a", Duration::milliseconds(3)), a), Status::kOk);
  ASSERT_EQ(exec.add_task(spec("b", Duration::milliseconds(1), 5, 2), b), Status::kOk);
  ASSERT_EQ(exec.start(), Status::kOk);
  Status s = Status::kOk;
  EXPECT_NO_HEAP(for (int i = 0; i < 2000 && ok(s); ++i) s = exec.step());
  EXPECT_EQ(s, Status::kOk);
  EXPECT_EQ(exec.health().frames + exec.health().missed_ticks, exec.next_tick());
  EXPECT_GT(exec.health().cycle_slips, 0u);  // the slip path ran under the guard too
}

}  // namespace
}  // namespace cairn::exec
