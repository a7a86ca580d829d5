#pragma once
// Events the executive raises (F Prime ActiveRateGroup's RateGroupCycleSlip, plus overruns and a held
// heartbeat). They wait in a fixed ring until the telemetry task drains them; when the ring is full, new events
// are dropped and counted (ExecutiveHealth::events_dropped), never blocking the frame.
#include <cstddef>
#include <cstdint>

#include "cairn/core/time.hpp"

namespace cairn::exec {

inline constexpr std::size_t kEventQueueCapacity = 32;

enum class ExecutiveEventKind : std::uint8_t { kCycleSlip, kTaskOverrun, kHeartbeatHeld };

struct ExecutiveEvent {
  ExecutiveEventKind kind = ExecutiveEventKind::kCycleSlip;
  Timestamp time{};          // when it was detected, on the executive's clock
  std::uint64_t tick = 0;    // the frame (slip, overrun) or the major frame (heartbeat held)
  std::uint32_t task = 0;    // task id (execution-order index) for overruns
  Duration measured{};       // execution time (overrun) or frame work (slip)
  Duration limit{};          // budget (overrun)
  Duration cpu{-1};          // the run's thread CPU time (overrun); negative when the clock does not measure it
  std::uint64_t missed = 0;  // missed ticks (slip)
};

}  // namespace cairn::exec
