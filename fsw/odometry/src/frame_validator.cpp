#include "cairn/odometry/frame_validator.hpp"

namespace cairn::odometry {
namespace {

constexpr std::uint8_t kCrcPoly = 0x1D;
constexpr unsigned kCounterModulus = 16;

}  // namespace

std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes, std::uint8_t crc_state) noexcept {
  // Bitwise: 8 steps per byte keeps it table-free; frames have at most 10 protected bytes.
  std::uint8_t crc = crc_state;
  for (const std::uint8_t b : bytes) {
    crc = static_cast<std::uint8_t>(crc ^ b);
    for (int i = 0; i < 8; ++i) {
      crc = (crc & 0x80U) != 0 ? static_cast<std::uint8_t>((crc << 1) ^ kCrcPoly) : static_cast<std::uint8_t>(crc << 1);
    }
  }
  return static_cast<std::uint8_t>(crc ^ 0xFFU);
}

std::uint8_t rover_checksum(std::uint32_t id, std::span<const std::uint8_t> data, std::size_t checksum_byte) noexcept {
  const std::array<std::uint8_t, 2> id_bytes{static_cast<std::uint8_t>(id & 0xFFU),
                                             static_cast<std::uint8_t>((id >> 8) & 0xFFU)};
  // Continue the running CRC (undo the final xor between pieces) so the result is one CRC over the sequence.
  std::uint8_t state = static_cast<std::uint8_t>(crc8_sae_j1850(id_bytes) ^ 0xFFU);
  if (checksum_byte < data.size()) {
    state = static_cast<std::uint8_t>(crc8_sae_j1850(data.first(checksum_byte), state) ^ 0xFFU);
    state = static_cast<std::uint8_t>(crc8_sae_j1850(data.subspan(checksum_byte + 1), state) ^ 0xFFU);
  } else {
    state = static_cast<std::uint8_t>(crc8_sae_j1850(data, state) ^ 0xFFU);
  }
  return static_cast<std::uint8_t>(state ^ 0xFFU);
}

Status FrameValidator::init(const DbcTables& tables, const FrameValidatorConfig& config) noexcept {
  tables_ = &tables;
  config_ = config;
  counters_ = {};
  protection_.assign(tables.message_count, Protection{});
  refused_ = nullptr;
  for (std::size_t m = 0; m < tables.message_count; ++m) {
    const MessageDef& msg = tables.messages[m];
    refused_ = &msg;
    Protection p;
    const int counter = tables.find_signal(msg, config.counter_signal);
    const int checksum = tables.find_signal(msg, config.checksum_signal);
    if (counter >= 0) {
      const SignalDef& s = tables.signals[static_cast<std::size_t>(counter)];
      if (s.length != 4 || s.type != ValueType::kUnsigned || is_multiplexed(s.mux) || !s.decodable) return Status::kConfig;
      p.counter_signal = static_cast<std::int32_t>(counter);
    }
    if (checksum >= 0) {
      const SignalDef& s = tables.signals[static_cast<std::size_t>(checksum)];
      // Byte-aligned 8 bits: Intel start bit 8k, or Motorola start bit 8k + 7.
      const bool aligned = s.order == ByteOrder::kIntel ? s.start_bit % 8 == 0 : s.start_bit % 8 == 7;
      if (s.length != 8 || s.type != ValueType::kUnsigned || !aligned || is_multiplexed(s.mux) || !s.decodable) {
        return Status::kConfig;
      }
      p.checksum_byte = static_cast<std::int16_t>(s.start_bit / 8);
    }
    if (config.require_protection && (p.counter_signal < 0 || p.checksum_byte < 0)) return Status::kConfig;
    protection_[m] = p;
  }
  refused_ = nullptr;
  return Status::kOk;
}

void FrameValidator::reset_sequences() noexcept {
  for (Protection& p : protection_) p.seen = false;
}

FrameVerdict FrameValidator::check(const hal::CanFrame& frame, const MessageDef** message) noexcept {
  if (message != nullptr) *message = nullptr;
  if (tables_ == nullptr) {
    ++counters_.unknown_id;
    return FrameVerdict::kUnknownId;
  }
  if (frame.error() || frame.remote()) {
    ++counters_.not_data;
    return FrameVerdict::kNotData;
  }
  const MessageDef* msg = tables_->find(frame.id, frame.extended());
  if (msg == nullptr) {
    ++counters_.unknown_id;
    return FrameVerdict::kUnknownId;
  }
  if (message != nullptr) *message = msg;
  if (frame.len != msg->length) {
    ++counters_.wrong_length;
    return FrameVerdict::kWrongLength;
  }
  Protection& p = protection_[tables_->index_of(*msg)];
  const std::span<const std::uint8_t> data(frame.data.data(), frame.len);
  if (p.checksum_byte >= 0) {
    const auto at = static_cast<std::size_t>(p.checksum_byte);
    if (rover_checksum(frame.id, data, at) != data[at]) {
      ++counters_.bad_checksum;
      return FrameVerdict::kBadChecksum;
    }
  }
  if (p.counter_signal >= 0) {
    const auto counter = static_cast<std::uint8_t>(extract_raw(tables_->signals[static_cast<std::size_t>(p.counter_signal)], data));
    if (p.seen) {
      const unsigned delta = (counter + kCounterModulus - p.last_counter) % kCounterModulus;
      if (delta == 0) {
        ++counters_.repeated_counter;
        return FrameVerdict::kRepeatedCounter;
      }
      if (delta > config_.max_counter_jump) {
        p.last_counter = counter;
        ++counters_.counter_jumps;
        return FrameVerdict::kCounterJump;
      }
      counters_.frames_lost += delta - 1;
    }
    p.seen = true;
    p.last_counter = counter;
  }
  ++counters_.accepted;
  return FrameVerdict::kAccepted;
}

Status FrameValidator::seal(hal::CanFrame& frame, std::uint8_t counter) const noexcept {
  if (tables_ == nullptr) return Status::kConfig;
  const MessageDef* msg = tables_->find(frame.id, frame.extended());
  if (msg == nullptr) return Status::kNotFound;
  if (frame.len != msg->length) return Status::kInvalidInput;
  const Protection& p = protection_[tables_->index_of(*msg)];
  const std::span<std::uint8_t> data(frame.data.data(), frame.len);
  if (p.counter_signal >= 0) {
    insert_raw(tables_->signals[static_cast<std::size_t>(p.counter_signal)], counter % kCounterModulus, data);
  }
  if (p.checksum_byte >= 0) {
    const auto at = static_cast<std::size_t>(p.checksum_byte);
    data[at] = rover_checksum(frame.id, data, at);
  }
  return Status::kOk;
}

}  // namespace cairn::odometry
