#pragma once
// End-to-end protection of the rover's CAN messages (docs/can-icd.md, "Integrity"): every frame is checked for
// its length, its CRC-8 and its 4-bit rolling counter before any signal reaches the estimator. Bad frames are
// rejected and counted, never fatal (ARCHITECTURE.md, "Errors"). The scheme follows AUTOSAR E2E profile 1
// (CRC-8/SAE-J1850 with the data id folded in, a rolling counter with a maximum accepted jump).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "cairn/core/status.hpp"
#include "cairn/hal/can_bus.hpp"
#include "cairn/odometry/dbc.hpp"

namespace cairn::odometry {

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, final xor 0xFF (check value 0x4B for "123456789").
[[nodiscard]] std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes,
                                          std::uint8_t crc_state = 0xFF) noexcept;
// The rover checksum: CRC-8/SAE-J1850 over the id as two little-endian bytes (id & 0xFF, (id >> 8) & 0xFF),
// then every data byte except the checksum byte, in order.
[[nodiscard]] std::uint8_t rover_checksum(std::uint32_t id, std::span<const std::uint8_t> data,
                                          std::size_t checksum_byte) noexcept;

enum class FrameVerdict : std::uint8_t {
  kAccepted,
  kUnknownId,      // not in the DBC: ignored
  kNotData,        // a remote or error frame
  kWrongLength,    // data length differs from the DBC's
  kBadChecksum,
  kRepeatedCounter,  // the same rolling counter as the last accepted frame: stale, a duplicate
  kCounterJump,      // the counter moved further than max_counter_jump: out of sequence (resynchronises)
};

struct FrameValidatorCounters {
  std::uint64_t accepted = 0;
  std::uint64_t unknown_id = 0;
  std::uint64_t not_data = 0;
  std::uint64_t wrong_length = 0;
  std::uint64_t bad_checksum = 0;
  std::uint64_t repeated_counter = 0;
  std::uint64_t counter_jumps = 0;
  std::uint64_t frames_lost = 0;  // counter gaps inside accepted sequences (delta - 1)
};

struct FrameValidatorConfig {
  std::string_view counter_signal = "COUNTER";
  std::string_view checksum_signal = "CHECKSUM";
  // Largest accepted counter step (1 = no frame lost). Steps up to this are accepted and the missing frames
  // counted; larger steps are rejected once and the counter resynchronised to the new value.
  std::uint8_t max_counter_jump = 7;
  // Messages of the tables without both signals are checked for their length only; when true they are
  // rejected at init instead (the rover DBC protects every message).
  bool require_protection = true;
};

class FrameValidator {
 public:
  // Binds to `tables`, which must outlive the validator. kConfig when a counter is not a 4-bit unsigned
  // signal, a checksum not a byte-aligned 8-bit unsigned signal, or (require_protection) one is missing.
  [[nodiscard]] Status init(const DbcTables& tables, const FrameValidatorConfig& config = {}) noexcept;
  // After a kConfig from init(): the message whose COUNTER or CHECKSUM is missing or unusable.
  [[nodiscard]] const MessageDef* refused() const noexcept { return refused_; }

  // Checks one received frame and updates the counters. `message` (optional) receives the matched message.
  [[nodiscard]] FrameVerdict check(const hal::CanFrame& frame, const MessageDef** message = nullptr) noexcept;

  // Forgets the counter history of every message (after a bus reopen: the next frame is accepted as a start).
  void reset_sequences() noexcept;

  [[nodiscard]] const FrameValidatorCounters& counters() const noexcept { return counters_; }

  // For senders (simulator, tools): writes the rolling counter and then the checksum into an encoded frame.
  [[nodiscard]] Status seal(hal::CanFrame& frame, std::uint8_t counter) const noexcept;

 private:
  struct Protection {
    std::int32_t counter_signal = -1;  // index into tables.signals
    std::int16_t checksum_byte = -1;
    bool seen = false;
    std::uint8_t last_counter = 0;
  };
  const DbcTables* tables_ = nullptr;
  FrameValidatorConfig config_{};
  std::vector<Protection> protection_;
  const MessageDef* refused_ = nullptr;  // one per message of the tables, sized by init()
  FrameValidatorCounters counters_{};
};

[[nodiscard]] constexpr const char* to_string(FrameVerdict v) noexcept {
  switch (v) {
    case FrameVerdict::kAccepted: return "accepted";
    case FrameVerdict::kUnknownId: return "unknown id";
    case FrameVerdict::kNotData: return "not a data frame";
    case FrameVerdict::kWrongLength: return "wrong length";
    case FrameVerdict::kBadChecksum: return "bad checksum";
    case FrameVerdict::kRepeatedCounter: return "repeated counter";
    case FrameVerdict::kCounterJump: return "counter jump";
  }
  return "unknown";
}

}  // namespace cairn::odometry
