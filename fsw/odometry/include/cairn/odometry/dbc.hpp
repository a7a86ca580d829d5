#pragma once
// DBC decode tables: parsed once at init from a DBC file, then used to decode and encode CAN frames with
// no heap, no exceptions and bounded loops (ARCHITECTURE.md, "Memory").
//
// Read (Vector "DBC File Format Documentation" 1.0.x, section 8):
//   BO_ <id> <name>: <length> <transmitter>                       (id bit 31 set = 29-bit id)
//   SG_ <name> [M|m<k>|m<k>M|m] : <start>|<length>@<0|1><+|-> (<factor>,<offset>) [<min>|<max>] "<unit>" <rx>
//   SG_MUL_VAL_ <id> <signal> <switch> <low>-<high>[, ...];      (extended multiplexing)
//   SIG_VALTYPE_ <id> <signal> : <1|2>;                           (IEEE float / double signals)
//   VAL_ <id> <signal> <value> "<text>" ...;                      (value descriptions)
//   BA_ "GenMsgCycleTime" BO_ <id> <ms>;                          (cycle times, as opendbc writes them)
// @1 = Intel (little endian; start = LSB), @0 = Motorola (big endian; start = MSB in the DBC's sawtooth
// numbering). Every other statement is skipped, including multi-line quoted strings.
//
// Real DBC files bend the format; what canmatrix reads, this parser reads too, and each recoverable quirk
// becomes a warning with its line and what was assumed: the NS_ list is ignored whatever it holds, a statement
// missing its ';' ends where the next statement begins, Vector's zero-byte VECTOR__INDEPENDENT_SIG_MSG is
// skipped, a unit longer than kMaxDbcUnitLength is truncated, and a signal whose bits run past its message's
// length is kept but never decoded. Whatever cannot be decoded as written is an error naming its line.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "cairn/core/status.hpp"
#include "cairn/hal/can_bus.hpp"
#include "cairn/core/fixed_string.hpp"

#ifndef CAIRN_MAX_DBC_MESSAGES
#define CAIRN_MAX_DBC_MESSAGES 128
#endif
#ifndef CAIRN_MAX_DBC_SIGNALS
#define CAIRN_MAX_DBC_SIGNALS 1024
#endif

namespace cairn::odometry {

// Flight capacities (CMake options CAIRN_MAX_DBC_MESSAGES / CAIRN_MAX_DBC_SIGNALS). They bound the messages the
// flight program keeps, which are the configured ones, not the file: a vehicle DBC of any size loads. Ground
// tools parse with DbcSizing::kWholeFile and get tables sized to the file instead.
inline constexpr std::size_t kMaxDbcMessages = CAIRN_MAX_DBC_MESSAGES;
inline constexpr std::size_t kMaxDbcSignals = CAIRN_MAX_DBC_SIGNALS;
inline constexpr std::size_t kMaxSignalsPerMessage = 64;
inline constexpr std::size_t kMaxDbcNameLength = 63;
inline constexpr std::size_t kMaxDbcUnitLength = 31;
inline constexpr std::size_t kDbcErrorMessageLength = 160;
// Message and signal indices are 16-bit (DecodedSignal, SignalValue, lookup); a whole file holds at most this many.
inline constexpr std::size_t kMaxDbcIndexedEntries = 65535;
// Switches above a multiplexed signal (extended multiplexing nests them); bounds the decode walk.
inline constexpr std::size_t kMaxMuxDepth = 8;

using DbcName = cairn::FixedString<kMaxDbcNameLength>;
using DbcUnit = cairn::FixedString<kMaxDbcUnitLength>;

enum class ByteOrder : std::uint8_t { kIntel, kMotorola };
enum class ValueType : std::uint8_t { kUnsigned, kSigned, kFloat32, kFloat64 };
// kMultiplexedSwitch: a switch that is itself multiplexed (m<k>M, extended multiplexing).
enum class MuxRole : std::uint8_t { kPlain, kSwitch, kMultiplexed, kMultiplexedSwitch };

[[nodiscard]] constexpr bool is_multiplexed(MuxRole r) noexcept {
  return r == MuxRole::kMultiplexed || r == MuxRole::kMultiplexedSwitch;
}
[[nodiscard]] constexpr bool is_switch(MuxRole r) noexcept {
  return r == MuxRole::kSwitch || r == MuxRole::kMultiplexedSwitch;
}

// Switch values [low, high] for which a signal of extended multiplexing is present (SG_MUL_VAL_).
struct MuxRange {
  std::uint64_t low = 0;
  std::uint64_t high = 0;
};

// One VAL_ entry: the raw value and its text (in DbcTables::value_text).
struct ValueDescription {
  std::int64_t value = 0;
  std::uint32_t text_offset = 0;
  std::uint32_t text_length = 0;
};

struct SignalDef {
  DbcName name;
  DbcUnit unit;
  double factor = 1.0;
  double offset = 0.0;
  double minimum = 0.0;
  double maximum = 0.0;
  // Multiplexed signals are decoded only when their switch is decoded and its raw value equals mux_value, or
  // lies in one of the SG_MUL_VAL_ ranges when the signal has any.
  std::uint64_t mux_value = 0;
  std::int32_t mux_switch = -1;       // index into DbcTables::signals of the switch above, or -1
  std::uint32_t first_mux_range = 0;  // into DbcTables::mux_ranges
  std::uint32_t mux_range_count = 0;
  std::uint32_t first_value = 0;      // into DbcTables::values (VAL_), sorted by value
  std::uint32_t value_count = 0;
  std::uint16_t start_bit = 0;  // as written in the DBC
  std::uint8_t length = 0;      // bits, 1..64
  ByteOrder order = ByteOrder::kIntel;
  ValueType type = ValueType::kUnsigned;
  MuxRole mux = MuxRole::kPlain;
  bool decodable = true;        // false when its bits run past the message's length: kept, never decoded
  std::uint16_t message = 0;    // index into DbcTables::messages
};

struct MessageDef {
  DbcName name;
  DbcName transmitter;
  std::uint32_t id = 0;          // without the DBC's bit 31
  bool extended = false;
  std::uint8_t length = 0;       // bytes
  std::uint16_t first_signal = 0;
  std::uint16_t signal_count = 0;
  std::int32_t mux_switch = -1;  // the top switch (M): index into DbcTables::signals, or -1 when not multiplexed
  std::uint32_t cycle_time_ms = 0;  // GenMsgCycleTime; 0 when the DBC gives none
  std::uint32_t line = 0;        // the BO_ line in the DBC, for messages that cite it
};

struct DbcParseError {
  int line = 0;  // 1-based; 0 when the error is not tied to a line (file unreadable, a configured name)
  std::array<char, kDbcErrorMessageLength> message{};
};

struct DbcWarning {
  int line = 0;
  std::string message;  // what was found and what was assumed
};

// The tables own buffers sized once, when parsing ends; nothing grows them afterwards.
struct DbcTables {
  std::vector<MessageDef> messages;
  std::size_t message_count = 0;
  std::vector<SignalDef> signals;
  std::size_t signal_count = 0;
  std::vector<MuxRange> mux_ranges;
  std::vector<ValueDescription> values;
  std::vector<char> value_text;
  // Lookup: keys (id | extended << 31) sorted ascending, with the message index beside each.
  std::vector<std::uint32_t> lookup_keys;
  std::vector<std::uint16_t> lookup_index;
  // BO_ lines with an 11-bit id above 0x7FF and no extended bit: kept (never matched by a real frame) and
  // counted, because published DBCs (opendbc's Honda files) contain them.
  std::size_t nonconforming_ids = 0;
  std::size_t max_signals_per_message = 0;  // sizes a decode buffer for any message of these tables
  std::size_t skipped_messages = 0;         // BO_ blocks read but not kept (not configured, or independent)

  [[nodiscard]] const MessageDef* find(std::uint32_t id, bool extended) const noexcept;
  [[nodiscard]] const MessageDef* find(std::string_view name) const noexcept;
  [[nodiscard]] std::span<const SignalDef> signals_of(const MessageDef& m) const noexcept {
    return {signals.data() + m.first_signal, m.signal_count};
  }
  [[nodiscard]] std::span<const ValueDescription> values_of(const SignalDef& s) const noexcept {
    return {values.data() + s.first_value, s.value_count};
  }
  [[nodiscard]] std::span<const MuxRange> mux_ranges_of(const SignalDef& s) const noexcept {
    return {mux_ranges.data() + s.first_mux_range, s.mux_range_count};
  }
  [[nodiscard]] std::string_view text_of(const ValueDescription& v) const noexcept {
    return {value_text.data() + v.text_offset, v.text_length};
  }
  // Index into `signals` of `name` in message m, or -1.
  [[nodiscard]] int find_signal(const MessageDef& m, std::string_view name) const noexcept;
  [[nodiscard]] std::uint16_t index_of(const MessageDef& m) const noexcept {
    return static_cast<std::uint16_t>(&m - messages.data());
  }
};

enum class DbcSizing : std::uint8_t {
  kFlightMaxima,  // the kept messages must fit kMaxDbcMessages, kMaxDbcSignals and kMaxSignalsPerMessage
  kWholeFile,     // ground tools: as large as the file (up to kMaxDbcIndexedEntries signals)
};

struct DbcParseOptions {
  // The messages to keep, by name; empty keeps every message. A name the DBC does not define is an error.
  std::span<const std::string_view> messages{};
  DbcSizing sizing = DbcSizing::kFlightMaxima;
  // Receives the recoverable quirks (line, what was assumed); null drops them.
  std::vector<DbcWarning>* warnings = nullptr;
};

// Init-time parsing (allocates). On failure `error` holds the line and what was expected, and `out` is empty.
[[nodiscard]] Status parse_dbc(std::string_view text, DbcTables& out, DbcParseError& error,
                               const DbcParseOptions& options = {});
[[nodiscard]] Status load_dbc(const char* path, DbcTables& out, DbcParseError& error,
                              const DbcParseOptions& options = {});

// ---- Runtime: no heap, no exceptions ----

struct DecodedSignal {
  std::uint16_t signal = 0;  // index into DbcTables::signals
  double value = 0.0;        // physical value: raw * factor + offset
  std::uint64_t raw = 0;     // the signal's bits as on the bus, zero-extended
};

struct SignalValue {
  std::uint16_t signal = 0;
  double value = 0.0;        // physical value
};

// The raw bits of `sig` in `data` (which must hold the signal's bytes; decode_frame checks the length).
[[nodiscard]] std::uint64_t extract_raw(const SignalDef& sig, std::span<const std::uint8_t> data) noexcept;
// Writes the low `sig.length` bits of `raw` into `data`, leaving the other bits untouched.
void insert_raw(const SignalDef& sig, std::uint64_t raw, std::span<std::uint8_t> data) noexcept;
[[nodiscard]] double raw_to_physical(const SignalDef& sig, std::uint64_t raw) noexcept;
// Whether `sig`'s switches select it in `data` (true for a signal that is not multiplexed).
[[nodiscard]] bool multiplex_selects(const DbcTables& tables, const SignalDef& sig,
                                     std::span<const std::uint8_t> data) noexcept;
// The nearest raw value; kOutOfRange when it does not fit the signal's bits, kInvalidInput for a NaN value
// or a zero factor.
[[nodiscard]] Status physical_to_raw(const SignalDef& sig, double value, std::uint64_t& raw) noexcept;

// Decodes every decodable signal of `frame` (multiplexed signals only when their switches select them) into `out`.
//   kOk; kNotFound for an id not in the tables; kInvalidInput for a remote or error frame or a data length
//   other than the message's; kFull when `out` is too small (the first out.size() are written).
// `message` (optional) receives the matched message.
[[nodiscard]] Status decode_frame(const DbcTables& tables, const hal::CanFrame& frame, std::span<DecodedSignal> out,
                                  std::size_t& count, const MessageDef** message = nullptr) noexcept;
[[nodiscard]] Status decode_message(const DbcTables& tables, const MessageDef& message,
                                    std::span<const std::uint8_t> data, std::span<DecodedSignal> out,
                                    std::size_t& count) noexcept;

// Builds `frame` (id, flags, length, data) for `message` from physical values; signals not listed are 0 on
// the bus. kInvalidInput when a value names a signal of another message or one that is never decoded; kOutOfRange when a value does not
// fit (the frame is then incomplete and must not be sent). FD framing when the message is longer than 8 bytes.
[[nodiscard]] Status encode_frame(const DbcTables& tables, const MessageDef& message,
                                  std::span<const SignalValue> values, hal::CanFrame& frame) noexcept;

}  // namespace cairn::odometry
