// Filling health telemetry from the executive and driver counters (requirement TLM-09).
#include <gtest/gtest.h>

#include "cairn/telemetry/health_fill.hpp"

namespace cairn::telemetry {
namespace {

TEST(HealthFill, CopiesExecutiveTimingWithSaturationAndWrap) {
  exec::ExecutiveHealth e;
  e.task_count = 2;
  e.frames = (1ULL << 32) + 5;  // wraps modulo 2^32
  e.cycle_slips = 2;
  e.missed_ticks = 3;
  e.total_overruns = 4;
  e.frame_max = Duration::seconds(10);  // saturates
  e.frame_total = Duration::milliseconds(20);
  e.major_frames = 3;
  e.last_major_healthy = false;
  e.tasks[0].runs = 10;
  e.tasks[0].total = Duration::microseconds(100);
  e.tasks[0].max = Duration::microseconds(25);
  e.tasks[0].overruns = 1;
  e.tasks[1].runs = 4;
  e.tasks[1].skipped = 2;
  e.tasks[2].runs = 99;  // beyond task_count: not sent
  HealthTelemetry h;
  fill_executive(e, h);
  EXPECT_EQ(h.frames, 5u);
  EXPECT_EQ(h.cycle_slips, 2u);
  EXPECT_EQ(h.missed_ticks, 3u);
  EXPECT_EQ(h.total_overruns, 4u);
  EXPECT_EQ(h.frame_max_ns, 0xFFFF'FFFFu);
  EXPECT_EQ(h.task_count, 2);
  EXPECT_EQ(h.tasks[0].mean_ns, 10'000u);
  EXPECT_EQ(h.tasks[0].max_ns, 25'000u);
  EXPECT_EQ(h.tasks[0].overruns, 1u);
  EXPECT_EQ(h.tasks[1].skipped, 2u);
  EXPECT_EQ(h.tasks[2].runs, 0u);
  EXPECT_NE(h.fault_flags & fault_flags::kHeartbeatHeld, 0u);
  e.last_major_healthy = true;
  fill_executive(e, h);
  EXPECT_EQ(h.fault_flags & fault_flags::kHeartbeatHeld, 0u);
  EXPECT_NE(h.exec_flags & exec_flags::kLastMajorHealthy, 0u);
}

TEST(HealthFill, CopiesDriverCountersAndFlagsBusOff) {
  HealthTelemetry h;
  hal::CanBusCounters can;
  can.frames_received = 1000;
  can.error_frames = 3;
  can.rx_overflows = 1;
  can.malformed = 6;
  fill_can(can, hal::CanBusState::kBusOff, h);
  EXPECT_EQ(h.can_malformed, 6u);
  EXPECT_EQ(h.can_frames, 1000u);
  EXPECT_EQ(h.can_error_frames, 3u);
  EXPECT_EQ(h.can_bus_state, 3);
  EXPECT_NE(h.fault_flags & fault_flags::kCanBusOff, 0u);
  fill_can(can, hal::CanBusState::kErrorActive, h);
  EXPECT_EQ(h.fault_flags & fault_flags::kCanBusOff, 0u);
  hal::CameraCounters cam;
  cam.frames = 50;
  cam.drops = 2;
  cam.incomplete = 3;
  cam.timestamp_errors = 4;
  cam.pool_exhausted = 5;
  fill_camera(cam, h);
  EXPECT_EQ(h.camera_frames, 50u);
  EXPECT_EQ(h.camera_drops, 2u);
  EXPECT_EQ(h.camera_bad_frames, 3u);
  EXPECT_EQ(h.camera_time_errors, 4u);
  EXPECT_EQ(h.camera_pool_exhausted, 5u);
  hal::DatagramCounters udp;
  udp.sent = 77;
  udp.send_failures = 5;
  fill_udp(udp, h);
  EXPECT_EQ(h.udp_sent, 77u);
  EXPECT_EQ(h.udp_send_failures, 5u);
}

TEST(HealthFill, ExecutiveEventsBecomeNumericEventPackets) {
  exec::ExecutiveEvent slip;
  slip.kind = exec::ExecutiveEventKind::kCycleSlip;
  slip.time = Timestamp::from_ns(77);
  slip.tick = 1234;
  slip.missed = 2;
  slip.measured = Duration::milliseconds(25);
  const Event e = to_event(slip);
  EXPECT_EQ(e.id, EventId::kCycleSlip);
  EXPECT_EQ(e.severity, EventSeverity::kWarningHigh);
  EXPECT_EQ(e.time, slip.time);
  EXPECT_EQ(e.arg_count, 3);
  EXPECT_EQ(e.args[0], 1234);
  EXPECT_EQ(e.args[1], 2);
  EXPECT_EQ(e.args[2], 25'000'000);
  exec::ExecutiveEvent overrun;
  overrun.kind = exec::ExecutiveEventKind::kTaskOverrun;
  overrun.task = 3;
  overrun.measured = Duration::microseconds(2500);
  overrun.limit = Duration::milliseconds(2);
  overrun.cpu = Duration::microseconds(300);
  const Event o = to_event(overrun);
  EXPECT_EQ(o.id, EventId::kTaskOverrun);
  EXPECT_EQ(o.arg_count, 4);
  EXPECT_EQ(o.args[0], 3);
  EXPECT_EQ(o.args[1], 2'500'000);
  EXPECT_EQ(o.args[2], 2'000'000);
  EXPECT_EQ(o.args[3], 300'000);
}

}  // namespace
}  // namespace cairn::telemetry
