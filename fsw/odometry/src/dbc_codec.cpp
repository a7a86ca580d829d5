// Runtime signal decoding and encoding over the DBC tables: no heap, bounded loops (at most 9 bytes per signal,
// the message's signals per frame, kMaxMuxDepth switches above a signal).
#include <algorithm>
#include <bit>
#include <cmath>

#include "cairn/odometry/dbc.hpp"

namespace cairn::odometry {
namespace {

constexpr std::uint32_t kExtendedKeyBit = 0x80000000U;

constexpr std::uint64_t low_mask(unsigned bits) noexcept {
  return bits >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << bits) - 1U);
}

}  // namespace

const MessageDef* DbcTables::find(std::uint32_t id, bool extended) const noexcept {
  const std::uint32_t key = id | (extended ? kExtendedKeyBit : 0U);
  const auto* begin = lookup_keys.data();
  const auto* end = begin + message_count;
  const auto* it = std::lower_bound(begin, end, key);
  if (it == end || *it != key) return nullptr;
  return &messages[lookup_index[static_cast<std::size_t>(it - begin)]];
}

const MessageDef* DbcTables::find(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < message_count; ++i) {
    if (messages[i].name == name) return &messages[i];
  }
  return nullptr;
}

int DbcTables::find_signal(const MessageDef& m, std::string_view name) const noexcept {
  for (std::size_t i = m.first_signal; i < static_cast<std::size_t>(m.first_signal) + m.signal_count; ++i) {
    if (signals[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

namespace {

// Visits the payload pieces a signal occupies, one per byte: visit(byte, shift, count, raw_bit) says that `count`
// bits of the signal sit at bit `shift` of payload byte `byte` and at bit `raw_bit` of the raw value. Decoding and
// encoding walk the same pieces, so the two byte orders are defined once.
template <typename Visit>
void for_each_piece(const SignalDef& sig, std::size_t size, Visit&& visit) noexcept {
  const unsigned length = sig.length;
  if (sig.order == ByteOrder::kIntel) {
    // Intel: bit k of the signal is bit (start + k) of the little-endian payload.
    unsigned done = 0;
    unsigned bit = sig.start_bit;
    while (done < length && bit / 8U < size) {
      const unsigned shift = bit % 8U;
      const unsigned count = std::min(8U - shift, length - done);
      visit(bit / 8U, shift, count, done);
      done += count;
      bit += count;
    }
  } else {
    // Motorola: start is the MSB; the signal runs down its byte, then on from bit 7 of the next byte.
    unsigned remaining = length;
    std::size_t byte = sig.start_bit / 8U;
    unsigned top = sig.start_bit % 8U;
    while (remaining > 0 && byte < size) {
      const unsigned count = std::min(top + 1U, remaining);
      visit(byte, top + 1U - count, count, remaining - count);
      remaining -= count;
      ++byte;
      top = 7;
    }
  }
}

}  // namespace

std::uint64_t extract_raw(const SignalDef& sig, std::span<const std::uint8_t> data) noexcept {
  std::uint64_t raw = 0;
  for_each_piece(sig, data.size(), [&](std::size_t byte, unsigned shift, unsigned count, unsigned raw_bit) {
    raw |= ((static_cast<std::uint64_t>(data[byte]) >> shift) & low_mask(count)) << raw_bit;
  });
  return raw;
}

void insert_raw(const SignalDef& sig, std::uint64_t raw, std::span<std::uint8_t> data) noexcept {
  raw &= low_mask(sig.length);
  for_each_piece(sig, data.size(), [&](std::size_t byte, unsigned shift, unsigned count, unsigned raw_bit) {
    const auto mask = static_cast<unsigned>(low_mask(count) << shift);
    const auto piece = static_cast<unsigned>(((raw >> raw_bit) & low_mask(count)) << shift);
    data[byte] = static_cast<std::uint8_t>((data[byte] & ~mask) | piece);
  });
}

double raw_to_physical(const SignalDef& sig, std::uint64_t raw) noexcept {
  double v = 0.0;
  switch (sig.type) {
    case ValueType::kUnsigned:
      v = static_cast<double>(raw);
      break;
    case ValueType::kSigned: {
      // Two's complement sign extension from `length` bits.
      const std::uint64_t sign = std::uint64_t{1} << (sig.length - 1U);
      const std::uint64_t extended = (raw & sign) != 0 ? (raw | ~low_mask(sig.length)) : raw;
      v = static_cast<double>(static_cast<std::int64_t>(extended));
      break;
    }
    case ValueType::kFloat32:
      v = static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(raw)));
      break;
    case ValueType::kFloat64:
      v = std::bit_cast<double>(raw);
      break;
  }
  return v * sig.factor + sig.offset;
}

Status physical_to_raw(const SignalDef& sig, double value, std::uint64_t& raw) noexcept {
  if (std::isnan(value) || sig.factor == 0.0) return Status::kInvalidInput;
  const double scaled = (value - sig.offset) / sig.factor;
  switch (sig.type) {
    case ValueType::kFloat32:
      raw = std::bit_cast<std::uint32_t>(static_cast<float>(scaled));
      return Status::kOk;
    case ValueType::kFloat64:
      raw = std::bit_cast<std::uint64_t>(scaled);
      return Status::kOk;
    case ValueType::kUnsigned: {
      const double r = std::round(scaled);
      if (!(r >= 0.0) || r >= std::ldexp(1.0, sig.length)) return Status::kOutOfRange;
      raw = static_cast<std::uint64_t>(r);
      return Status::kOk;
    }
    case ValueType::kSigned: {
      const double r = std::round(scaled);
      const double half = std::ldexp(1.0, sig.length - 1);
      if (!(r >= -half) || r >= half) return Status::kOutOfRange;
      raw = static_cast<std::uint64_t>(static_cast<std::int64_t>(r)) & low_mask(sig.length);
      return Status::kOk;
    }
  }
  return Status::kInvalidInput;
}

bool multiplex_selects(const DbcTables& tables, const SignalDef& sig, std::span<const std::uint8_t> data) noexcept {
  const SignalDef* s = &sig;
  for (std::size_t depth = 0; depth <= kMaxMuxDepth; ++depth) {  // the parser bounds every chain by kMaxMuxDepth
    if (!is_multiplexed(s->mux)) return true;
    const SignalDef& sw = tables.signals[static_cast<std::size_t>(s->mux_switch)];
    if (!sw.decodable) return false;
    const std::uint64_t raw = extract_raw(sw, data);
    const std::span<const MuxRange> ranges = tables.mux_ranges_of(*s);
    bool selected = ranges.empty() && raw == s->mux_value;
    for (const MuxRange& r : ranges) selected = selected || (raw >= r.low && raw <= r.high);
    if (!selected) return false;
    s = &sw;
  }
  return false;
}

Status decode_message(const DbcTables& tables, const MessageDef& message, std::span<const std::uint8_t> data,
                      std::span<DecodedSignal> out, std::size_t& count) noexcept {
  count = 0;
  if (data.size() != message.length) return Status::kInvalidInput;
  const std::size_t first = message.first_signal;
  for (std::size_t i = first; i < first + message.signal_count; ++i) {
    const SignalDef& sig = tables.signals[i];
    if (!sig.decodable || !multiplex_selects(tables, sig, data)) continue;
    if (count == out.size()) return Status::kFull;
    const std::uint64_t raw = extract_raw(sig, data);
    out[count++] = DecodedSignal{static_cast<std::uint16_t>(i), raw_to_physical(sig, raw), raw};
  }
  return Status::kOk;
}

Status decode_frame(const DbcTables& tables, const hal::CanFrame& frame, std::span<DecodedSignal> out,
                    std::size_t& count, const MessageDef** message) noexcept {
  count = 0;
  if (message != nullptr) *message = nullptr;
  if (frame.error() || frame.remote() || frame.len > hal::kCanMaxData) return Status::kInvalidInput;
  const MessageDef* m = tables.find(frame.id, frame.extended());
  if (m == nullptr) return Status::kNotFound;
  if (message != nullptr) *message = m;
  return decode_message(tables, *m, std::span<const std::uint8_t>(frame.data.data(), frame.len), out, count);
}

Status encode_frame(const DbcTables& tables, const MessageDef& message, std::span<const SignalValue> values,
                    hal::CanFrame& frame) noexcept {
  const Timestamp time = frame.time;
  frame = hal::CanFrame{};
  frame.time = time;
  frame.id = message.id;
  frame.len = message.length;
  if (message.extended) frame.flags |= hal::can_flags::kExtended;
  if (message.length > 8) frame.flags |= hal::can_flags::kFd;
  const std::span<std::uint8_t> data(frame.data.data(), frame.len);
  for (const SignalValue& v : values) {
    if (v.signal < message.first_signal || v.signal >= message.first_signal + message.signal_count) {
      return Status::kInvalidInput;
    }
    const SignalDef& sig = tables.signals[v.signal];
    if (!sig.decodable) return Status::kInvalidInput;
    std::uint64_t raw = 0;
    const Status s = physical_to_raw(sig, v.value, raw);
    if (!ok(s)) return s;
    insert_raw(sig, raw, data);
  }
  return Status::kOk;
}

}  // namespace cairn::odometry
