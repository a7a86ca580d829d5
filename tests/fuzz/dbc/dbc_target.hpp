#pragma once
// Fuzz target: a DBC file's text, parsed three ways: with the flight maxima (the default), sized to the whole
// file (the ground tools), and kept to every other message of the file by name (the flight program's filter).
// Properties: parse_dbc never reads outside the text or overruns its tables; a failure says why; every warning
// names a line and says something; on success the tables are consistent (counts within capacity for the flight,
// each message's signals inside the table, switches inside their message, ranges and value tables inside theirs,
// the lookup finds every message), the filtered parse keeps exactly the named messages, and every signal decoded
// from a message-length payload is decodable, has a raw value within its bit length that insert_raw/extract_raw
// reproduce, and is selected by its switches.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "cairn/odometry/dbc.hpp"
#include "fuzz_check.hpp"

namespace cairn::fuzz {

inline void check_dbc_tables(const odometry::DbcTables& tables, const std::uint8_t* data, std::size_t size) {
  CAIRN_FUZZ_CHECK(tables.message_count == tables.messages.size() && tables.signal_count == tables.signals.size());
  std::vector<odometry::DecodedSignal> decoded(tables.max_signals_per_message);
  for (std::size_t mi = 0; mi < tables.message_count; ++mi) {
    const odometry::MessageDef& m = tables.messages[mi];
    const std::size_t end = std::size_t{m.first_signal} + m.signal_count;
    CAIRN_FUZZ_CHECK(m.length <= hal::kCanMaxData);
    CAIRN_FUZZ_CHECK(end <= tables.signal_count && m.signal_count <= tables.max_signals_per_message);
    const odometry::MessageDef* found = tables.find(m.id, m.extended);
    CAIRN_FUZZ_CHECK(found != nullptr && found->id == m.id && found->extended == m.extended);
    CAIRN_FUZZ_CHECK(m.mux_switch < 0 ||
                     (static_cast<std::size_t>(m.mux_switch) >= m.first_signal && static_cast<std::size_t>(m.mux_switch) < end));
    for (const odometry::SignalDef& sig : tables.signals_of(m)) {
      CAIRN_FUZZ_CHECK(sig.message == mi);
      CAIRN_FUZZ_CHECK(std::size_t{sig.first_value} + sig.value_count <= tables.values.size());
      CAIRN_FUZZ_CHECK(std::size_t{sig.first_mux_range} + sig.mux_range_count <= tables.mux_ranges.size());
      for (const odometry::ValueDescription& v : tables.values_of(sig)) {
        CAIRN_FUZZ_CHECK(std::size_t{v.text_offset} + v.text_length <= tables.value_text.size());
      }
      if (odometry::is_multiplexed(sig.mux)) {
        CAIRN_FUZZ_CHECK(sig.mux_switch >= static_cast<std::int32_t>(m.first_signal) &&
                         static_cast<std::size_t>(sig.mux_switch) < end);
        CAIRN_FUZZ_CHECK(odometry::is_switch(tables.signals[static_cast<std::size_t>(sig.mux_switch)].mux));
      }
    }

    // A payload drawn from the input itself, so that the fuzzer steers the bits too.
    std::array<std::uint8_t, hal::kCanMaxData> payload{};
    for (std::size_t i = 0; i < m.length; ++i) payload[i] = size > 0 ? data[(mi * 7 + i) % size] : 0;
    const std::span<const std::uint8_t> bytes_in(payload.data(), m.length);
    std::size_t count = 0;
    CAIRN_FUZZ_CHECK(odometry::decode_message(tables, m, bytes_in, decoded, count) == Status::kOk);
    CAIRN_FUZZ_CHECK(count <= m.signal_count);
    for (std::size_t k = 0; k < count; ++k) {
      const odometry::SignalDef& sig = tables.signals[decoded[k].signal];
      CAIRN_FUZZ_CHECK(sig.message == mi && sig.decodable && odometry::multiplex_selects(tables, sig, bytes_in));
      CAIRN_FUZZ_CHECK(sig.length >= 1 && sig.length <= 64);
      CAIRN_FUZZ_CHECK(sig.length == 64 || (decoded[k].raw >> sig.length) == 0);
      std::array<std::uint8_t, hal::kCanMaxData> bytes{};
      odometry::insert_raw(sig, decoded[k].raw, std::span<std::uint8_t>(bytes.data(), m.length));
      CAIRN_FUZZ_CHECK(odometry::extract_raw(sig, std::span<const std::uint8_t>(bytes.data(), m.length)) ==
                       decoded[k].raw);
    }
  }
}

inline int fuzz_dbc(const std::uint8_t* data, std::size_t size) {
  static odometry::DbcTables tables;  // one input at a time
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  odometry::DbcParseError error{};
  std::vector<odometry::DbcWarning> warnings;
  odometry::DbcParseOptions flight;
  flight.warnings = &warnings;
  const Status flight_status = odometry::parse_dbc(text, tables, error, flight);
  for (const odometry::DbcWarning& w : warnings) CAIRN_FUZZ_CHECK(w.line >= 1 && !w.message.empty());
  if (flight_status == Status::kOk) {
    CAIRN_FUZZ_CHECK(tables.message_count <= odometry::kMaxDbcMessages);
    CAIRN_FUZZ_CHECK(tables.signal_count <= odometry::kMaxDbcSignals);
    CAIRN_FUZZ_CHECK(tables.max_signals_per_message <= odometry::kMaxSignalsPerMessage);
    check_dbc_tables(tables, data, size);
  } else {
    CAIRN_FUZZ_CHECK(error.message[0] != '\0' && tables.message_count == 0);
  }

  odometry::DbcParseOptions whole;
  whole.sizing = odometry::DbcSizing::kWholeFile;
  if (odometry::parse_dbc(text, tables, error, whole) != Status::kOk) {
    CAIRN_FUZZ_CHECK(error.message[0] != '\0' && flight_status != Status::kOk);
    return 0;
  }
  check_dbc_tables(tables, data, size);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < tables.message_count; i += 2) names.emplace_back(tables.messages[i].name.view());
  const std::vector<std::string_view> wanted(names.begin(), names.end());
  odometry::DbcParseOptions kept = whole;
  kept.messages = wanted;
  CAIRN_FUZZ_CHECK(odometry::parse_dbc(text, tables, error, kept) == Status::kOk);
  for (const odometry::MessageDef& m : tables.messages) {
    bool named = false;
    for (const std::string_view w : wanted) named = named || m.name == w;
    CAIRN_FUZZ_CHECK(named);
  }
  for (const std::string_view w : wanted) CAIRN_FUZZ_CHECK(tables.find(w) != nullptr);
  check_dbc_tables(tables, data, size);
  return 0;
}

}  // namespace cairn::fuzz
