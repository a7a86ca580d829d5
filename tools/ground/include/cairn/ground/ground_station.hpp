#pragma once
// GroundStation: the receive-side bookkeeping of cairn-ground, independent of sockets so it can be tested with
// byte buffers. Decodes each datagram, counts CRC and format errors, tracks the 14-bit sequence count per APID
// (gaps = discontinuities, missing = packets lost in them), and forwards poses and health to writers.
#include <array>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include "cairn/telemetry/decoder.hpp"

namespace cairn::ground {

struct ApidStats {
  std::uint64_t packets = 0;
  std::uint64_t sequence_gaps = 0;    // times the count jumped forward by more than one
  std::uint64_t missing_packets = 0;  // packets skipped over by those jumps
  std::uint64_t duplicates = 0;
  std::uint64_t out_of_order = 0;     // a count behind the last one (late or reordered)
  bool seen = false;
  std::uint16_t last_sequence = 0;
};

struct GroundSummary {
  std::uint64_t datagrams = 0;
  std::uint64_t packets = 0;  // decoded successfully
  std::uint64_t crc_errors = 0;
  std::uint64_t malformed = 0;  // any other decode failure
  std::uint64_t unknown_apid = 0;
  std::uint64_t events = 0;
  std::array<ApidStats, telemetry::kApidCount> apid{};
  std::optional<telemetry::HealthTelemetry> last_health;
  std::optional<telemetry::PoseTelemetry> last_pose;
  [[nodiscard]] std::uint64_t sequence_gaps() const noexcept;
  [[nodiscard]] std::uint64_t missing_packets() const noexcept;
};

class GroundStation {
 public:
  // Writers are optional (null = not recorded). The station does not own the files.
  GroundStation(std::FILE* tum, std::FILE* csv);
  // The decoded packet (valid until the next call), or null when the datagram did not decode.
  const telemetry::DecodedPacket* on_datagram(std::span<const std::uint8_t> bytes);
  [[nodiscard]] const GroundSummary& summary() const noexcept { return summary_; }
  [[nodiscard]] std::string status_line() const;
  [[nodiscard]] nlohmann::json summary_json() const;
  [[nodiscard]] std::string summary_text() const;

 private:
  void track_sequence(telemetry::Apid apid, std::uint16_t count);
  void write_tum(const telemetry::PoseTelemetry& pose);
  void write_csv(const telemetry::HealthTelemetry& health, std::uint16_t sequence);

  std::FILE* tum_;
  std::FILE* csv_;
  bool csv_header_written_ = false;
  GroundSummary summary_;
  telemetry::DecodedPacket scratch_{};
};

// The CSV header line (without newline) matching the rows GroundStation writes.
[[nodiscard]] std::string health_csv_header();

}  // namespace cairn::ground
