// The replay clock in both modes, the target's monotonic clock, and the start of a recording's timeline.
#include "cairn/replay/replay_clock.hpp"

#include <gtest/gtest.h>

#include "cairn/clock/monotonic_clock.hpp"
#include "cairn/replay/recording.hpp"
#include "temp_dir.hpp"

namespace cairn::replay {
namespace {

TEST(ReplayClockFast, StartsAtTheRecordingStartAndJumpsToEachDeadline) {
  const Timestamp start = Timestamp::from_ns(1'403'715'273'262'142'976);
  ReplayClock clock(ReplayClockMode::kFast, start);
  EXPECT_EQ(clock.now(), start);
  EXPECT_EQ(clock.now(), start);  // logical time does not pass by itself
  const auto wall_before = clock::monotonic_now();
  ASSERT_EQ(clock.sleep_until(start + Duration::seconds(3600)), Status::kOk);
  EXPECT_LT((clock::monotonic_now() - wall_before).ns, 100'000'000);  // an hour of recording, at once
  EXPECT_EQ(clock.now(), start + Duration::seconds(3600));
}

TEST(ReplayClockFast, NeverRunsBackwards) {
  ReplayClock clock(ReplayClockMode::kFast, Timestamp::from_ns(1000));
  ASSERT_EQ(clock.sleep_until(Timestamp::from_ns(5000)), Status::kOk);
  ASSERT_EQ(clock.sleep_until(Timestamp::from_ns(2000)), Status::kOk);
  EXPECT_EQ(clock.now().ns, 5000);
  clock.restart(Timestamp::from_ns(10));
  EXPECT_EQ(clock.now().ns, 10);
}

TEST(ReplayClockRealTime, FollowsWallTimeFromTheRecordingStart) {
  const Timestamp start = Timestamp::from_ns(1'000'000'000'000);
  const auto wall0 = clock::monotonic_now();  // before the clock: every bound below is then one-sided and safe
  ReplayClock clock(ReplayClockMode::kRealTime, start);
  const Timestamp first = clock.now();
  EXPECT_GE(first, start);
  EXPECT_LT((first - start).ns, 500'000'000);
  ASSERT_EQ(clock.sleep_until(first + Duration::milliseconds(30)), Status::kOk);
  const Duration slept = clock::monotonic_now() - wall0;
  EXPECT_GE(slept.ns, 30'000'000);
  EXPECT_LT(slept.ns, 1'000'000'000);
  EXPECT_GE(clock.now(), first + Duration::milliseconds(30));
}

TEST(ReplayClockRealTime, SpeedScalesRecordingTimeAgainstWallTime) {
  const auto wall0 = clock::monotonic_now();
  ReplayClock clock(ReplayClockMode::kRealTime, Timestamp::from_ns(0), 10.0);
  ASSERT_EQ(clock.sleep_until(Timestamp::from_ns(200'000'000)), Status::kOk);  // 200 ms of recording
  const Duration slept = clock::monotonic_now() - wall0;
  EXPECT_GE(slept.ns, 20'000'000);   // 20 ms of wall time, not 200
  EXPECT_LT(slept.ns, 150'000'000);
}

TEST(ReplayClockRealTime, PastDeadlineReturnsAtOnce) {
  ReplayClock clock(ReplayClockMode::kRealTime, Timestamp::from_ns(1'000'000'000));
  const auto wall0 = clock::monotonic_now();
  ASSERT_EQ(clock.sleep_until(Timestamp::from_ns(0)), Status::kOk);
  EXPECT_LT((clock::monotonic_now() - wall0).ns, 100'000'000);
}

TEST(MonotonicClock, AdvancesAndSleepsToAnAbsoluteDeadline) {
  clock::MonotonicClock clock;
  const Timestamp t0 = clock.now();
  ASSERT_EQ(clock.sleep_until(t0 + Duration::milliseconds(5)), Status::kOk);
  const Timestamp t1 = clock.now();
  EXPECT_GE((t1 - t0).ns, 5'000'000);
  EXPECT_LT((t1 - t0).ns, 500'000'000);
  ASSERT_EQ(clock.sleep_until(t0), Status::kOk);  // in the past
  EXPECT_GE(clock.now(), t1);
}

TEST(MonotonicClock, ThreadCpuTimeGrowsWithWorkNotWithSleepAndOnlyRealTimeReplayHasIt) {
  clock::MonotonicClock clock;
  Duration c0{}, c1{}, c2{};
  ASSERT_TRUE(clock.thread_cpu_time(c0));
  const Timestamp w0 = clock.now();
  volatile double x = 1.0;
  // Work until 5 ms of CPU time have been charged (bounded by 5 s of wall time on a loaded machine).
  while (clock.thread_cpu_time(c1) && (c1 - c0).ns < 5'000'000 && (clock.now() - w0).ns < 5'000'000'000) {
    for (int i = 0; i < 1000; ++i) x = x * 1.0000001 + 1e-9;
  }
  EXPECT_GE((c1 - c0).ns, 5'000'000) << "busy work is this thread's CPU time";
  ASSERT_EQ(clock.sleep_until(clock.now() + Duration::milliseconds(30)), Status::kOk);
  ASSERT_TRUE(clock.thread_cpu_time(c2));
  EXPECT_LT((c2 - c1).ns, 10'000'000) << "30 ms asleep is not CPU time";
  Duration r{};
  ReplayClock fast(ReplayClockMode::kFast, Timestamp::from_ns(1));
  EXPECT_FALSE(fast.thread_cpu_time(r)) << "logical time has no CPU time";
  ReplayClock real(ReplayClockMode::kRealTime, Timestamp::from_ns(1));
  EXPECT_TRUE(real.thread_cpu_time(r));
  EXPECT_GT(r.ns, 0);
}

TEST(RecordingStart, IsTheEarlierOfTheFirstCanFrameAndTheFirstCameraFrame) {
  test::TempDir dir;
  dir.write("can.log", "# header\n(1700000000.500000) can0 123#00\n");
  dir.write("camera0/frames.csv", "timestamp_ns,filename\n1700000000400000000,a.pgm\n");
  const Result<Timestamp> both = recording_start(dir.path().string());
  ASSERT_TRUE(both.ok());
  EXPECT_EQ(both.value().ns, 1'700'000'000'400'000'000);
  dir.write("camera0/frames.csv", "timestamp_ns,filename\n1700000000600000000,a.pgm\n");
  EXPECT_EQ(recording_start(dir.path().string()).value().ns, 1'700'000'000'500'000'000);
  test::TempDir empty;
  EXPECT_EQ(recording_start(empty.path().string()).status(), Status::kNotFound);
}

}  // namespace
}  // namespace cairn::replay
