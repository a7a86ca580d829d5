#include "cairn/fault/fault_can_bus.hpp"

namespace cairn::fault {

void FaultCanBus::deliver(const hal::CanFrame& frame) noexcept {
  if (!ok(ready_.push(frame))) ++counters_.queue_overflows;
}

void FaultCanBus::process(hal::CanFrame frame) noexcept {
  const double t = timeline_.seconds(frame.time);
  if (inside_any(plan_.silence, t)) {
    ++counters_.silenced;
    return;
  }
  if (inside_any(plan_.burst, t)) {
    if (ok(held_.push(frame))) {
      ++counters_.held_in_bursts;
    } else {
      ++counters_.queue_overflows;
    }
    return;
  }
  // A frame outside every burst releases what the burst held, in order, before itself.
  while (!held_.empty()) {
    deliver(held_[0]);
    (void)held_.pop_front();
  }
  const Duration shift = jump_at(plan_.time_jumps, t);
  if (shift.ns != 0) {
    frame.time += shift;
    ++counters_.time_shifted;
  }
  // The rover ICD puts COUNTER in byte 6 bits 4-7 and CHECKSUM in byte 7 of every 8-byte frame.
  if (frame.len == 8 && random_.chance(plan_.corrupt_checksum)) {
    frame.data[7] = static_cast<std::uint8_t>(frame.data[7] ^ (1U + (random_.next() % 255U)));
    ++counters_.corrupted_checksums;
  }
  if (frame.len == 8 && random_.chance(plan_.corrupt_counter)) {
    const auto skip = static_cast<std::uint8_t>(2U + random_.next() % 14U);  // never the expected +1
    frame.data[6] = static_cast<std::uint8_t>((frame.data[6] & 0x0FU) | (((frame.data[6] >> 4) + skip) << 4));
    ++counters_.corrupted_counters;
  }
  if (frame.len > 0 && random_.chance(plan_.wrong_dlc)) {
    frame.len = static_cast<std::uint8_t>(frame.len - 1U);
    ++counters_.wrong_dlcs;
  }
  if (random_.chance(plan_.unknown_id)) {
    frame.id = plan_.unknown_id_value;
    ++counters_.unknown_ids;
  }
  const bool duplicate = random_.chance(plan_.duplicate);
  if (has_deferred_) {
    deliver(frame);
    if (duplicate) deliver(frame);
    deliver(deferred_);
    has_deferred_ = false;
    counters_.duplicates += duplicate ? 1U : 0U;
    return;
  }
  if (random_.chance(plan_.reorder)) {
    deferred_ = frame;
    has_deferred_ = true;
    ++counters_.reordered;
    return;
  }
  deliver(frame);
  if (duplicate) {
    deliver(frame);
    ++counters_.duplicates;
  }
}

Status FaultCanBus::receive(std::span<hal::CanFrame> out, std::size_t& count) noexcept {
  count = 0;
  std::size_t got = 0;
  // Read only what the caller has room for beyond the frames already waiting (duplicates and released bursts
  // queue up), so the ready queue drains instead of growing.
  const std::size_t room = out.size() > ready_.size() ? out.size() - ready_.size() : 0;
  const std::size_t want = room < batch_.size() ? room : batch_.size();
  const Status s = inner_.receive(std::span<hal::CanFrame>(batch_.data(), want), got);
  for (std::size_t i = 0; i < got && i < batch_.size(); ++i) process(batch_[i]);
  while (count < out.size() && !ready_.empty()) {
    out[count++] = ready_[0];
    (void)ready_.pop_front();
  }
  return s;
}

}  // namespace cairn::fault
