// The parser's last step: references between statements resolved (multiplexer switches, SG_MUL_VAL_ ranges,
// VAL_ tables), configured names checked, the id lookup sorted and every buffer trimmed to its final size.
#include <algorithm>
#include <utility>

#include "dbc_parser.hpp"

namespace cairn::odometry::detail {

bool Parser::wanted(std::string_view name) {
  if (options_.messages.empty()) return true;
  // Every entry of that name is found: a configuration may name a message twice (or a DBC define two of one
  // name), and neither may leave an entry "not defined".
  bool found = false;
  for (std::size_t i = 0; i < options_.messages.size(); ++i) {
    if (options_.messages[i] == name) {
      configured_found_[i] = true;
      found = true;
    }
  }
  return found;
}

Status Parser::finish() {
  for (std::size_t i = 0; i < options_.messages.size(); ++i) {
    if (!configured_found_[i]) {
      const std::string_view name = options_.messages[i];
      return fail(0, "configured message '%.*s' is not defined by the DBC (no BO_ with that name)",
                  static_cast<int>(std::min<std::size_t>(name.size(), 60)), name.data());
    }
  }
  if (const Status s = resolve_multiplexing(); !ok(s)) return s;
  pack_ranges();
  pack_values();
  if (const Status s = sort_lookup(); !ok(s)) return s;
  t_.message_count = t_.messages.size();
  t_.signal_count = t_.signals.size();
  for (const MessageDef& m : t_.messages) {
    t_.max_signals_per_message = std::max<std::size_t>(t_.max_signals_per_message, m.signal_count);
  }
  t_.messages.shrink_to_fit();
  t_.signals.shrink_to_fit();
  t_.mux_ranges.shrink_to_fit();
  t_.values.shrink_to_fit();
  t_.value_text.shrink_to_fit();
  return Status::kOk;
}

// Every multiplexed signal gets the switch above it: the one its SG_MUL_VAL_ names, else the message's only
// top-level switch. The chain of switches above a signal must end at a top-level switch within kMaxMuxDepth.
Status Parser::resolve_multiplexing() {
  for (const BareMux& b : bare_mux_) {
    const SignalDef& s = t_.signals[b.signal];
    if (s.mux_switch < 0) {
      return fail(b.line, "SG_ %s: a multiplexed signal without a value ('m') needs an SG_MUL_VAL_ line", s.name.c_str());
    }
  }
  for (MessageDef& m : t_.messages) {
    int top_switches = 0;
    for (const SignalDef& s : t_.signals_of(m)) top_switches += s.mux == MuxRole::kSwitch ? 1 : 0;
    for (std::size_t i = m.first_signal; i < static_cast<std::size_t>(m.first_signal) + m.signal_count; ++i) {
      SignalDef& s = t_.signals[i];
      if (!is_multiplexed(s.mux) || s.mux_switch >= 0) continue;
      if (top_switches != 1) {
        return fail(static_cast<int>(m.line),
                    top_switches == 0 ? "message %s has multiplexed signal %s but no multiplexer switch 'M'"
                                      : "message %s: multiplexed signal %s needs an SG_MUL_VAL_ line to say which of its switches selects it",
                    m.name.c_str(), s.name.c_str());
      }
      s.mux_switch = m.mux_switch;
    }
    for (std::size_t i = m.first_signal; i < static_cast<std::size_t>(m.first_signal) + m.signal_count; ++i) {
      const SignalDef* s = &t_.signals[i];
      std::size_t depth = 0;
      while (is_multiplexed(s->mux) && depth <= kMaxMuxDepth) {
        s = &t_.signals[static_cast<std::size_t>(s->mux_switch)];
        ++depth;
      }
      if (depth > kMaxMuxDepth) {
        return fail(static_cast<int>(m.line), "message %s: signal %s sits below more than %zu switches (or a loop of them)",
                    m.name.c_str(), t_.signals[i].name.c_str(), kMaxMuxDepth);
      }
    }
  }
  return Status::kOk;
}

void Parser::pack_ranges() {
  std::stable_sort(range_entries_.begin(), range_entries_.end(),
                   [](const RangeEntry& a, const RangeEntry& b) { return a.signal < b.signal; });
  t_.mux_ranges.reserve(range_entries_.size());
  for (std::size_t i = 0; i < range_entries_.size(); ++i) {
    SignalDef& s = t_.signals[range_entries_[i].signal];
    if (s.mux_range_count == 0) s.first_mux_range = static_cast<std::uint32_t>(t_.mux_ranges.size());
    ++s.mux_range_count;
    t_.mux_ranges.push_back(range_entries_[i].range);
  }
}

// One table per signal, sorted by value; a value described twice keeps its last text (as canmatrix does). A
// signal with several VAL_ statements gets the union.
void Parser::pack_values() {
  std::stable_sort(value_entries_.begin(), value_entries_.end(), [](const ValueEntry& a, const ValueEntry& b) {
    return a.signal != b.signal ? a.signal < b.signal : a.value < b.value;
  });
  std::size_t text_size = 0;
  for (const ValueEntry& e : value_entries_) text_size += e.text.size();
  t_.values.reserve(value_entries_.size());
  t_.value_text.reserve(text_size);
  for (std::size_t i = 0; i < value_entries_.size(); ++i) {
    const ValueEntry& e = value_entries_[i];
    if (i + 1 < value_entries_.size() && value_entries_[i + 1].signal == e.signal && value_entries_[i + 1].value == e.value) {
      continue;
    }
    SignalDef& s = t_.signals[e.signal];
    if (s.value_count == 0) s.first_value = static_cast<std::uint32_t>(t_.values.size());
    ++s.value_count;
    t_.values.push_back(ValueDescription{e.value, static_cast<std::uint32_t>(t_.value_text.size()),
                                         static_cast<std::uint32_t>(e.text.size())});
    t_.value_text.insert(t_.value_text.end(), e.text.begin(), e.text.end());
  }
}

Status Parser::sort_lookup() {
  std::vector<std::pair<std::uint32_t, std::uint16_t>> pairs;
  pairs.reserve(t_.messages.size());
  for (std::size_t i = 0; i < t_.messages.size(); ++i) {
    const MessageDef& m = t_.messages[i];
    pairs.emplace_back(m.id | (m.extended ? 0x80000000U : 0U), static_cast<std::uint16_t>(i));
  }
  std::sort(pairs.begin(), pairs.end());
  t_.lookup_keys.resize(pairs.size());
  t_.lookup_index.resize(pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    t_.lookup_keys[i] = pairs[i].first;
    t_.lookup_index[i] = pairs[i].second;
  }
  return Status::kOk;
}

}  // namespace cairn::odometry::detail
