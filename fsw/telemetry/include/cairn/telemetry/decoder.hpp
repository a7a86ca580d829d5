#pragma once
// Validating decoder for cairn telemetry packets (ground tool, tests, fuzzing). Checks framing before content:
// size, length field, CRC, header constants, time code, APID, the APID's fixed size, field ranges.
#include <cstddef>
#include <cstdint>
#include <span>

#include "cairn/core/status.hpp"
#include "cairn/telemetry/packets.hpp"
#include "cairn/telemetry/space_packet.hpp"

namespace cairn::telemetry {

enum class DecodeError : std::uint8_t {
  kNone = 0,
  kTooShort,          // fewer bytes than headers + CRC
  kLengthMismatch,    // packet data length field disagrees with the datagram size
  kCrcMismatch,
  kBadHeader,         // version != 0, not telemetry, no secondary header, or segmented
  kBadTimeCode,       // P-field is not 0x2F or fine time has bits above 24
  kUnknownApid,
  kWrongSizeForApid,
  kBadField,          // e.g. arg_count > 4, task_count > 16, mode out of range
};
[[nodiscard]] const char* to_string(DecodeError e) noexcept;

struct DecodedPacket {
  PrimaryHeader header{};
  Timestamp time{};
  Apid apid = Apid::kPose;  // which of the members below holds the content
  PoseTelemetry pose{};
  HealthTelemetry health{};
  Event event{};
  MapTelemetry map{};
};

// kOk, or kInvalidInput (malformed, CRC) / kNotFound (valid framing, unknown APID), with the reason in `error`.
[[nodiscard]] Status decode_packet(std::span<const std::uint8_t> bytes, DecodedPacket& out,
                                   DecodeError& error) noexcept;

}  // namespace cairn::telemetry
