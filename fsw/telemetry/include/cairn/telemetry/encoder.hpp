#pragma once
// PacketEncoder: frames telemetry into caller-provided buffers and owns the per-APID 14-bit sequence counters.
// No heap, no exceptions; a failed encode (buffer too small, time not representable) leaves the counter alone so
// the ground sees no false gap.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "cairn/core/status.hpp"
#include "cairn/telemetry/packets.hpp"
#include "cairn/telemetry/space_packet.hpp"

namespace cairn::telemetry {

class PacketEncoder {
 public:
  // Each returns the packet's size in bytes, or kFull (buffer too small), kOutOfRange (time), kInvalidInput.
  [[nodiscard]] Result<std::size_t> encode(const PoseTelemetry& pose, std::span<std::uint8_t> out) noexcept;
  [[nodiscard]] Result<std::size_t> encode(const HealthTelemetry& health, std::span<std::uint8_t> out) noexcept;
  [[nodiscard]] Result<std::size_t> encode(const Event& event, std::span<std::uint8_t> out) noexcept;
  [[nodiscard]] Result<std::size_t> encode(const MapTelemetry& map, std::span<std::uint8_t> out) noexcept;

  [[nodiscard]] std::uint16_t next_sequence(Apid apid) const noexcept { return sequence_[apid_index(apid)]; }
  // Sets the next sequence count of an APID (tests, or continuing a count across a restart).
  void set_next_sequence(Apid apid, std::uint16_t count) noexcept {
    sequence_[apid_index(apid)] = static_cast<std::uint16_t>(count % kSequenceModulus);
  }

 private:
  std::array<std::uint16_t, kApidCount> sequence_{};
};

}  // namespace cairn::telemetry
