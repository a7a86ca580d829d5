#pragma once
// Time faults and a failing destination: a hal::Clock that jumps, and a hal::DatagramLink whose destination
// goes down (sends refused) during windows of the plan, as an unplugged ground station would.
#include "cairn/fault/fault_plan.hpp"
#include "cairn/hal/clock.hpp"
#include "cairn/hal/datagram_link.hpp"

namespace cairn::fault {

class FaultClock final : public hal::Clock {
 public:
  FaultClock(hal::Clock& inner, const std::array<TimeJump, kMaxWindows>& jumps) noexcept
      : inner_(inner), jumps_(jumps) {}
  void set_origin(Timestamp origin) noexcept { timeline_.set_origin(origin); }
  [[nodiscard]] Timestamp now() noexcept override {
    const Timestamp t = inner_.now();
    return t + jump_at(jumps_, timeline_.seconds(t));
  }
  // The deadline is on the jumped timeline; the inner clock waits for the same instant on its own.
  [[nodiscard]] Status sleep_until(Timestamp deadline) noexcept override {
    const Timestamp t = inner_.now();
    return inner_.sleep_until(deadline - jump_at(jumps_, timeline_.seconds(t)));
  }
  // A jump moves the timeline, not the CPU time the thread has used.
  [[nodiscard]] bool thread_cpu_time(Duration& out) noexcept override { return inner_.thread_cpu_time(out); }

 private:
  hal::Clock& inner_;
  std::array<TimeJump, kMaxWindows> jumps_;
  FaultTimeline timeline_;
};

class FaultLink final : public hal::DatagramLink {
 public:
  // `clock` dates the sends; windows are seconds from the first send.
  FaultLink(hal::DatagramLink& inner, hal::Clock& clock, const std::array<Window, kMaxWindows>& down) noexcept
      : inner_(inner), clock_(clock), down_(down) {}
  [[nodiscard]] Status send(std::span<const std::uint8_t> datagram) noexcept override {
    if (inside_any(down_, timeline_.seconds(clock_.now()))) {
      ++refused_;
      return Status::kIoError;
    }
    return inner_.send(datagram);
  }
  [[nodiscard]] Status receive(std::span<std::uint8_t> out, std::size_t& size) noexcept override {
    return inner_.receive(out, size);
  }
  [[nodiscard]] hal::DatagramCounters counters() const noexcept override {
    hal::DatagramCounters c = inner_.counters();
    c.send_failures += refused_;
    c.refused += refused_;
    return c;
  }

 private:
  hal::DatagramLink& inner_;
  hal::Clock& clock_;
  std::array<Window, kMaxWindows> down_;
  FaultTimeline timeline_;
  std::uint64_t refused_ = 0;
};

}  // namespace cairn::fault
