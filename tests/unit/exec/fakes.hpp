#pragma once
// Test doubles for the executive: a logical clock (time moves only when a test or a task says so) and a GPIO that
// records what was written.
#include <cstdint>
#include <vector>

#include "cairn/exec/task.hpp"
#include "cairn/hal/clock.hpp"
#include "cairn/test/fake_clock.hpp"
#include "cairn/hal/gpio.hpp"

namespace cairn::exec::test {

using FakeClock = cairn::test::FakeClock;

class FakeGpio final : public hal::Gpio {
 public:
  struct Write {
    std::uint32_t line;
    bool high;
  };
  Status set_output(std::uint32_t line, bool high) noexcept override {
    if (!ok(write_status)) return write_status;
    if (writes.size() < writes.capacity()) writes.push_back({line, high});  // reserved up front: no heap in step()
    return Status::kOk;
  }
  Status read_edges(std::span<hal::GpioEdge>, std::size_t& count) noexcept override {
    count = 0;
    return Status::kEmpty;
  }
  hal::GpioCounters counters() const noexcept override { return {}; }

  std::vector<Write> writes;  // reserve() before use
  Status write_status = Status::kOk;
};

// A task that logs the frames it ran in and simulates execution time by advancing the fake clock.
class RecordingTask final : public Task {
 public:
  struct Run {
    std::uint64_t tick;
    Timestamp deadline;
    Timestamp frame_start;
    Timestamp began;
  };
  RecordingTask(FakeClock& clock, Duration work) : clock_(clock), work_(work) { runs.reserve(4096); }
  void run(const TickContext& context) noexcept override {
    if (runs.size() < runs.capacity()) runs.push_back({context.tick, context.deadline, context.frame_start, clock_.now()});
    if (order_log != nullptr && order_log->size() < order_log->capacity()) order_log->push_back(id);
    Duration work = work_;
    if (context.tick == extra_at_tick) work += extra;
    clock_.advance(work);
  }

  std::vector<Run> runs;
  std::vector<int>* order_log = nullptr;
  int id = 0;
  std::uint64_t extra_at_tick = UINT64_MAX;  // one frame where the task takes `extra` longer
  Duration extra{};

 private:
  FakeClock& clock_;
  Duration work_;
};

}  // namespace cairn::exec::test
