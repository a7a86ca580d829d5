#pragma once
// A hal::CanBus that breaks the frames of another one: silence, bursts (frames held back and delivered at
// once), corrupted checksum or counter (the rover ICD's byte 7 and byte 6 bits 4-7, docs/can-icd.md), a wrong
// DLC, unknown ids, duplicates, out-of-order delivery and timestamp jumps. Bounded and allocation-free: frames
// wait in fixed queues whose overflow is counted.
#include <cstdint>

#include "cairn/core/ring_buffer.hpp"
#include "cairn/fault/fault_plan.hpp"
#include "cairn/hal/can_bus.hpp"

namespace cairn::fault {

struct CanFaultPlan {
  std::uint64_t seed = 1;
  std::array<Window, kMaxWindows> silence{};  // frames received inside are lost
  std::array<Window, kMaxWindows> burst{};    // frames received inside are held, then delivered together
  std::array<TimeJump, kMaxWindows> time_jumps{};
  // Probabilities per frame.
  double corrupt_checksum = 0.0;
  double corrupt_counter = 0.0;
  double wrong_dlc = 0.0;
  double unknown_id = 0.0;
  double duplicate = 0.0;
  double reorder = 0.0;  // the frame is delivered after the next one
  std::uint32_t unknown_id_value = 0x7EF;  // an id no rover message uses
};

struct CanFaultCounters {
  std::uint64_t silenced = 0;
  std::uint64_t held_in_bursts = 0;
  std::uint64_t corrupted_checksums = 0;
  std::uint64_t corrupted_counters = 0;
  std::uint64_t wrong_dlcs = 0;
  std::uint64_t unknown_ids = 0;
  std::uint64_t duplicates = 0;
  std::uint64_t reordered = 0;
  std::uint64_t time_shifted = 0;
  std::uint64_t queue_overflows = 0;  // frames lost because a fault queue was full
};

class FaultCanBus final : public hal::CanBus {
 public:
  static constexpr std::size_t kQueue = 1024;  // frames delivered but not yet read, and frames held by a burst
  static constexpr std::size_t kBatch = 64;    // frames read from the inner bus per call

  FaultCanBus(hal::CanBus& inner, const CanFaultPlan& plan) noexcept : inner_(inner), plan_(plan), random_(plan.seed) {}
  void set_origin(Timestamp origin) noexcept { timeline_.set_origin(origin); }

  [[nodiscard]] Status receive(std::span<hal::CanFrame> out, std::size_t& count) noexcept override;
  [[nodiscard]] Status send(const hal::CanFrame& frame) noexcept override { return inner_.send(frame); }
  [[nodiscard]] Status set_filters(std::span<const hal::CanFilter> filters) noexcept override {
    return inner_.set_filters(filters);
  }
  [[nodiscard]] hal::CanBusState state() const noexcept override { return inner_.state(); }
  [[nodiscard]] hal::CanBusCounters counters() const noexcept override { return inner_.counters(); }
  [[nodiscard]] const CanFaultCounters& fault_counters() const noexcept { return counters_; }

 private:
  void deliver(const hal::CanFrame& frame) noexcept;
  void process(hal::CanFrame frame) noexcept;

  hal::CanBus& inner_;
  CanFaultPlan plan_;
  FaultRandom random_;
  FaultTimeline timeline_;
  std::array<hal::CanFrame, kBatch> batch_{};
  RingBuffer<hal::CanFrame, kQueue> ready_;
  RingBuffer<hal::CanFrame, kQueue> held_;
  hal::CanFrame deferred_{};
  bool has_deferred_ = false;
  CanFaultCounters counters_{};
};

}  // namespace cairn::fault
