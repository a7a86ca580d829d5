#include "cairn/telemetry/health_fill.hpp"

#include <algorithm>

namespace cairn::telemetry {

static_assert(kHealthTaskSlots == exec::kMaxTasks, "every executive task has a telemetry slot");

void fill_executive(const exec::ExecutiveHealth& e, HealthTelemetry& out) noexcept {
  out.frames = wrap32(e.frames);
  out.cycle_slips = wrap32(e.cycle_slips);
  out.missed_ticks = wrap32(e.missed_ticks);
  out.total_overruns = wrap32(e.total_overruns);
  out.frame_max_ns = saturate_ns(e.frame_max);
  out.frame_mean_ns = saturate_ns(e.frame_mean());
  out.wake_latency_max_ns = saturate_ns(e.wake_latency_max);
  out.heartbeat_toggles = wrap32(e.heartbeat_toggles);
  out.task_count = static_cast<std::uint8_t>(std::min(e.task_count, kHealthTaskSlots));
  out.exec_flags = static_cast<std::uint8_t>((e.last_major_healthy ? exec_flags::kLastMajorHealthy : 0) |
                                             (e.heartbeat_level ? exec_flags::kHeartbeatLevel : 0));
  for (std::size_t i = 0; i < kHealthTaskSlots; ++i) {
    TaskTiming t{};
    if (i < out.task_count) {
      const exec::TaskHealth& task = e.tasks[i];
      t.runs = wrap32(task.runs);
      t.overruns = wrap32(task.overruns);
      t.skipped = wrap32(task.skipped);
      t.max_ns = saturate_ns(task.max);
      t.mean_ns = saturate_ns(task.mean());
    }
    out.tasks[i] = t;
  }
  // The last complete major frame had a fault; only meaningful once one has completed.
  if (e.major_frames > 0 && !e.last_major_healthy) {
    out.fault_flags |= fault_flags::kHeartbeatHeld;
  } else {
    out.fault_flags &= ~fault_flags::kHeartbeatHeld;
  }
  if (e.clock_failures > 0) out.fault_flags |= fault_flags::kClockFailure;
}

void fill_can(const hal::CanBusCounters& c, hal::CanBusState state, HealthTelemetry& out) noexcept {
  out.can_frames = wrap32(c.frames_received);
  out.can_error_frames = wrap32(c.error_frames);
  out.can_rx_overflows = wrap32(c.rx_overflows);
  out.can_malformed = wrap32(c.malformed);
  out.can_bus_state = static_cast<std::uint8_t>(state);
  if (state == hal::CanBusState::kBusOff) {
    out.fault_flags |= fault_flags::kCanBusOff;
  } else {
    out.fault_flags &= ~fault_flags::kCanBusOff;
  }
}

void fill_camera(const hal::CameraCounters& c, HealthTelemetry& out) noexcept {
  out.camera_frames = wrap32(c.frames);
  out.camera_drops = wrap32(c.drops);
  out.camera_bad_frames = wrap32(c.incomplete);
  out.camera_time_errors = wrap32(c.timestamp_errors);
  out.camera_pool_exhausted = wrap32(c.pool_exhausted);
}

void fill_udp(const hal::DatagramCounters& c, HealthTelemetry& out) noexcept {
  out.udp_sent = wrap32(c.sent);
  out.udp_send_failures = wrap32(c.send_failures);
}

Event to_event(const exec::ExecutiveEvent& e) noexcept {
  Event out;
  out.time = e.time;
  switch (e.kind) {
    case exec::ExecutiveEventKind::kCycleSlip:
      out.id = EventId::kCycleSlip;
      out.severity = EventSeverity::kWarningHigh;  // F Prime: RateGroupCycleSlip is WARNING_HI
      out.arg_count = 3;
      out.args = {static_cast<std::int64_t>(e.tick), static_cast<std::int64_t>(e.missed), e.measured.ns, 0};
      break;
    case exec::ExecutiveEventKind::kTaskOverrun:
      out.id = EventId::kTaskOverrun;
      out.severity = EventSeverity::kWarningLow;
      out.arg_count = 4;
      out.args = {static_cast<std::int64_t>(e.task), e.measured.ns, e.limit.ns, e.cpu.ns};
      break;
    case exec::ExecutiveEventKind::kHeartbeatHeld:
      out.id = EventId::kHeartbeatHeld;
      out.severity = EventSeverity::kWarningHigh;
      out.arg_count = 1;
      out.args = {static_cast<std::int64_t>(e.tick), 0, 0, 0};
      break;
  }
  return out;
}

}  // namespace cairn::telemetry
