// Heartbeat/watchdog (F Prime Health HTH-007): the line toggles once per major frame only while every task met
// its budget and no frame slipped (requirement EXEC-12).
#include <gtest/gtest.h>

#include <vector>

#include "cairn/exec/executive.hpp"
#include "fakes.hpp"

namespace cairn::exec {
namespace {

using test::FakeClock;
using test::FakeGpio;
using test::RecordingTask;

struct Rig {
  FakeClock clock;
  FakeGpio gpio;
  Executive exec{clock, &gpio};
  RecordingTask task{clock, Duration::milliseconds(1)};

  explicit Rig(bool enabled = true) {
    gpio.writes.reserve(256);
    ExecutiveConfig c;
    c.minor_frame = Duration::milliseconds(10);
    c.minor_frames_per_major = 5;
    c.heartbeat_enabled = enabled;
    c.heartbeat_line = 3;
    EXPECT_EQ(exec.configure(c), Status::kOk);
    TaskSpec s;
    s.name = "t";
    s.budget = Duration::milliseconds(2);
    EXPECT_EQ(exec.add_task(s, task), Status::kOk);
    EXPECT_EQ(exec.start(), Status::kOk);
  }
};

TEST(ExecutiveHeartbeat, TogglesOncePerHealthyMajorFrame) {
  Rig rig;
  ASSERT_EQ(rig.exec.run_for(4), Status::kOk);
  EXPECT_TRUE(rig.gpio.writes.empty()) << "no toggle before the first major frame is complete";
  ASSERT_EQ(rig.exec.run_for(1 + 5 * 3), Status::kOk);
  ASSERT_EQ(rig.gpio.writes.size(), 4u);
  for (std::size_t i = 0; i < rig.gpio.writes.size(); ++i) {
    EXPECT_EQ(rig.gpio.writes[i].line, 3u);
    EXPECT_EQ(rig.gpio.writes[i].high, i % 2 == 0) << "write " << i << " must alternate the level";
  }
  EXPECT_TRUE(rig.exec.health().last_major_healthy);
  EXPECT_EQ(rig.exec.health().heartbeat_toggles, 4u);
}

TEST(ExecutiveHeartbeat, HoldsDuringAMajorFrameWithAnOverrunAndResumesAfter) {
  Rig rig;
  rig.task.extra_at_tick = 7;  // major frame 1 (ticks 5..9)
  rig.task.extra = Duration::milliseconds(2);
  ASSERT_EQ(rig.exec.run_for(15), Status::kOk);  // majors 0, 1, 2
  ASSERT_EQ(rig.gpio.writes.size(), 2u);          // majors 0 and 2 only
  EXPECT_TRUE(rig.gpio.writes[0].high);
  EXPECT_FALSE(rig.gpio.writes[1].high);
  EXPECT_EQ(rig.exec.health().unhealthy_major_frames, 1u);
  EXPECT_EQ(rig.exec.health().major_frames, 3u);
}

TEST(ExecutiveHeartbeat, HoldsDuringAMajorFrameWithACycleSlip) {
  Rig rig;
  rig.task.extra_at_tick = 2;  // 13 ms of work in a 10 ms frame (also an overrun)
  rig.task.extra = Duration::milliseconds(12);
  ASSERT_EQ(rig.exec.run_for(4), Status::kOk);  // ticks 0,1,2,(3 skipped),4 -> major 0 closes
  EXPECT_EQ(rig.exec.health().cycle_slips, 1u);
  EXPECT_TRUE(rig.gpio.writes.empty());
  EXPECT_FALSE(rig.exec.health().last_major_healthy);
  ASSERT_EQ(rig.exec.run_for(5), Status::kOk);
  EXPECT_EQ(rig.gpio.writes.size(), 1u);
}

TEST(ExecutiveHeartbeat, ADisabledHeartbeatNeverWrites) {
  Rig rig(false);
  ASSERT_EQ(rig.exec.run_for(20), Status::kOk);
  EXPECT_TRUE(rig.gpio.writes.empty());
  EXPECT_TRUE(rig.exec.health().last_major_healthy);
}

TEST(ExecutiveHeartbeat, AFailedGpioWriteIsCountedAndTheLevelKept) {
  Rig rig;
  rig.gpio.write_status = Status::kIoError;
  ASSERT_EQ(rig.exec.run_for(10), Status::kOk);
  EXPECT_EQ(rig.exec.health().heartbeat_write_failures, 2u);
  EXPECT_EQ(rig.exec.health().heartbeat_toggles, 0u);
  EXPECT_FALSE(rig.exec.health().heartbeat_level);
}

}  // namespace
}  // namespace cairn::exec
