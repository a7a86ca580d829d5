#pragma once
// Fuzz target: one telemetry datagram as the ground receives it. The input is decoded as given, and again with
// its CRC trailer recomputed, so that the fuzzer also reaches the checks behind the CRC. Properties: the decoder
// never reads outside the datagram; an accepted packet has the size of its APID, and re-encoding what was
// decoded gives a packet of that size that decodes to the same content (encode(decode(x)) is a fixed point).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "cairn/telemetry/crc16.hpp"
#include "cairn/telemetry/decoder.hpp"
#include "cairn/telemetry/encoder.hpp"
#include "fuzz_check.hpp"

namespace cairn::telemetry::fuzz_detail {

inline Result<std::size_t> reencode(const DecodedPacket& d, std::span<std::uint8_t> out) noexcept {
  PacketEncoder enc;
  enc.set_next_sequence(d.apid, d.header.sequence_count);
  switch (d.apid) {
    case Apid::kPose: return enc.encode(d.pose, out);
    case Apid::kHealth: return enc.encode(d.health, out);
    case Apid::kEvents: return enc.encode(d.event, out);
    case Apid::kMap: return enc.encode(d.map, out);
  }
  return Status::kInvalidInput;
}

inline void check_datagram(std::span<const std::uint8_t> bytes) {
  DecodedPacket first{};
  DecodeError error = DecodeError::kNone;
  const Status s = decode_packet(bytes, first, error);
  if (s != Status::kOk) {
    CAIRN_FUZZ_CHECK(error != DecodeError::kNone);
    CAIRN_FUZZ_CHECK((s == Status::kNotFound) == (error == DecodeError::kUnknownApid));
    return;
  }
  CAIRN_FUZZ_CHECK(error == DecodeError::kNone);
  const std::size_t expected = first.apid == Apid::kPose     ? kPosePacketSize
                               : first.apid == Apid::kHealth ? kHealthPacketSize
                                                             : kEventPacketSize;
  CAIRN_FUZZ_CHECK(bytes.size() == expected);

  std::array<std::uint8_t, kMaxPacketSize> once{};
  const Result<std::size_t> n1 = reencode(first, once);
  CAIRN_FUZZ_CHECK(n1.ok() && n1.value() == bytes.size());
  DecodedPacket second{};
  CAIRN_FUZZ_CHECK(decode_packet(std::span<const std::uint8_t>(once.data(), n1.value()), second, error) ==
                   Status::kOk);
  CAIRN_FUZZ_CHECK(second.apid == first.apid && second.header.sequence_count == first.header.sequence_count);
  // A decoded time re-encodes to the same fine tick (to_cuc and from_cuc both round to nearest).
  CAIRN_FUZZ_CHECK((second.time - first.time).ns == 0);
  std::array<std::uint8_t, kMaxPacketSize> twice{};
  const Result<std::size_t> n2 = reencode(second, twice);
  CAIRN_FUZZ_CHECK(n2.ok() && n2.value() == n1.value());
  CAIRN_FUZZ_CHECK(std::equal(once.begin(), once.begin() + static_cast<std::ptrdiff_t>(n1.value()), twice.begin()));
}

}  // namespace cairn::telemetry::fuzz_detail

namespace cairn::fuzz {

inline int fuzz_telemetry(const std::uint8_t* data, std::size_t size) {
  telemetry::fuzz_detail::check_datagram(std::span<const std::uint8_t>(data, size));
  if (size < telemetry::kCrcSize || size > telemetry::kMaxPacketSize) return 0;
  std::array<std::uint8_t, telemetry::kMaxPacketSize> fixed{};
  std::copy(data, data + size, fixed.begin());
  const std::uint16_t crc =
      telemetry::crc16_ccitt_false(std::span<const std::uint8_t>(fixed.data(), size - telemetry::kCrcSize));
  fixed[size - 2] = static_cast<std::uint8_t>(crc >> 8);
  fixed[size - 1] = static_cast<std::uint8_t>(crc & 0xFF);
  telemetry::fuzz_detail::check_datagram(std::span<const std::uint8_t>(fixed.data(), size));
  return 0;
}

}  // namespace cairn::fuzz
