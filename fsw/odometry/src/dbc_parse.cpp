// DBC text -> decode tables. Init-time code: std::string, containers and streams are allowed here, nowhere else.
// The statements are read one at a time (a statement may span lines) with the tokens of dbc_line_cursor.cpp;
// dbc_tables_finish.cpp then resolves the references between them and sizes the tables.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "dbc_parser.hpp"

namespace cairn::odometry::detail {
namespace {

constexpr std::uint32_t kDbcExtendedBit = 0x80000000U;
constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFFU;
constexpr std::uint32_t kMaxStandardId = 0x7FFU;
// Vector's pseudo message for signals mapped to no frame, written with or without the extended bit.
constexpr std::string_view kIndependentSignalsName = "VECTOR__INDEPENDENT_SIG_MSG";
constexpr std::uint32_t kIndependentSignalsId = 0x40000000U;
constexpr std::size_t kMaxDataBytes = 64;

// Statements read for their content; each ends with ';'.
constexpr std::string_view kReadStatements[] = {"VAL_", "BA_", "SG_MUL_VAL_", "SIG_VALTYPE_"};
// Statements we do not need; each ends with ';' (possibly after a multi-line string).
constexpr std::string_view kSkippedStatements[] = {
    "CM_",         "BA_DEF_",     "BA_DEF_DEF_", "VAL_TABLE_",     "SIG_GROUP_",   "BO_TX_BU_",
    "EV_",         "ENVVAR_DATA_", "SGTYPE_",     "SGTYPE_VAL_",    "SIG_TYPE_REF_", "BA_DEF_SGTYPE_",
    "BA_SGTYPE_",  "SIGTYPE_VALTYPE_", "BA_DEF_REL_", "BA_REL_",    "BA_DEF_DEF_REL_", "BU_SG_REL_",
    "BU_EV_REL_",  "BU_BO_REL_",  "CAT_DEF_",    "CAT_",           "FILTER",       "NS_DESC_",
    "SIG_TYPE_DEF_", "EV_DATA_"};
// Statements that occupy one line. NS_ and BU_ may continue with one name per line (their lists).
constexpr std::string_view kLineStatements[] = {"BO_", "SG_", "VERSION", "BS_", "BU_", "NS_"};

template <std::size_t N>
bool one_of(std::string_view word, const std::string_view (&list)[N]) {
  return std::find(std::begin(list), std::end(list), word) != std::end(list);
}

bool is_keyword(std::string_view word) {
  return one_of(word, kReadStatements) || one_of(word, kSkippedStatements) || one_of(word, kLineStatements);
}

// The first word of a line, and whether nothing but that word is on it (an NS_ or BU_ list entry).
struct FirstWord {
  std::string_view word;
  bool alone = false;
};

FirstWord first_word(std::string_view line) {
  LineCursor cur(line);
  FirstWord f;
  f.word = cur.identifier();
  f.alone = !f.word.empty() && cur.at_end();
  return f;
}

int clip(std::string_view s) { return static_cast<int>(std::min<std::size_t>(s.size(), 60)); }

}  // namespace

Status Parser::fail(int line, const char* fmt, ...) {
  error_.line = line;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(error_.message.data(), error_.message.size(), fmt, args);
  va_end(args);
  return Status::kConfig;
}

void Parser::warn(int line, const char* fmt, ...) {
  if (options_.warnings == nullptr) return;
  char text[kDbcErrorMessageLength + 64];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(text, sizeof text, fmt, args);
  va_end(args);
  options_.warnings->push_back(DbcWarning{line, text});
}

Status Parser::run(std::string_view text) {
  t_ = DbcTables{};
  std::size_t pos = 0;
  int line_no = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = text.substr(pos, end - pos);
    ++line_no;
    pos = end + 1;
    const Status s = line_of_text(line, line_no);
    if (!ok(s)) return s;
    if (nl == std::string_view::npos) break;
  }
  if (pending_) {
    if (in_string_) return fail(pending_line_, "%s: a quoted string never ends: expected '\"'", pending_keyword_.c_str());
    warn(pending_line_, "%s has no ';' before the end of the file: taken as ended there", pending_keyword_.c_str());
    const Status s = complete_statement();
    if (!ok(s)) return s;
  }
  return finish();
}

Status Parser::line_of_text(std::string_view line, int line_no) {
  const FirstWord first = first_word(line);
  if (pending_) {
    // A statement whose ';' is missing ends where the next one begins (as canmatrix reads it).
    if (!in_string_ && is_keyword(first.word) && !first.alone) {
      warn(pending_line_, "%s has no ';': taken as ended before line %d", pending_keyword_.c_str(), line_no);
      const Status s = complete_statement();
      if (!ok(s)) return s;
    } else {
      pending_text_ += '\n';
      return collect(line);
    }
  }
  LineCursor cur(line);
  if (cur.at_end()) return Status::kOk;
  if (in_list_) {
    if (first.alone) {
      if (!is_keyword(first.word) && list_keyword_ == "NS_") {
        warn(line_no, "NS_ entry '%.*s' is not a DBC keyword: the NS_ list is ignored", clip(first.word), first.word.data());
      }
      return Status::kOk;
    }
    in_list_ = false;
  }
  const std::string_view keyword = cur.identifier();
  if (keyword.empty()) {
    return fail(line_no, "expected a DBC keyword (BO_, SG_, CM_, BA_, VAL_, ...) at the start of the line");
  }
  if (keyword == "BO_") return message_line(cur, line_no);
  if (keyword == "SG_") return signal_line(cur, line_no);
  current_ = CurrentMessage::kNone;
  if (keyword == "NS_" || keyword == "BU_") {
    in_list_ = true;
    list_keyword_ = keyword;
    return Status::kOk;
  }
  if (one_of(keyword, kLineStatements)) return Status::kOk;
  if (one_of(keyword, kReadStatements) || one_of(keyword, kSkippedStatements)) {
    pending_ = true;
    pending_keyword_.assign(keyword);
    pending_line_ = line_no;
    pending_text_.clear();
    in_string_ = false;
    return collect(cur.rest());
  }
  return fail(line_no, "unknown keyword '%.*s': expected BO_, SG_, CM_, BA_, VAL_, ...", clip(keyword), keyword.data());
}

// Appends text to the pending statement up to its ';' outside quoted strings (which may span lines).
Status Parser::collect(std::string_view text) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string_ && c == '\\' && i + 1 < text.size()) {
      pending_text_ += c;
      pending_text_ += text[++i];
      continue;
    }
    if (c == '"') {
      in_string_ = !in_string_;
    } else if (c == ';' && !in_string_) {
      const Status s = complete_statement();
      if (!ok(s)) return s;
      const std::string_view after = text.substr(i + 1);
      LineCursor rest(after);
      if (!rest.at_end()) warn(pending_line_, "text after ';' ignored: '%.*s'", clip(after), after.data());
      return Status::kOk;
    }
    pending_text_ += c;
  }
  return Status::kOk;
}

Status Parser::complete_statement() {
  pending_ = false;
  in_string_ = false;
  LineCursor cur(pending_text_);
  const int line = pending_line_;
  if (pending_keyword_ == "VAL_") return value_statement(cur, line);
  if (pending_keyword_ == "BA_") return attribute_statement(cur, line);
  if (pending_keyword_ == "SG_MUL_VAL_") return mux_ranges_statement(cur, line);
  if (pending_keyword_ == "SIG_VALTYPE_") return valtype_statement(cur, line);
  return Status::kOk;
}

// BO_ <id> <name>: <length> <transmitter>
Status Parser::message_line(LineCursor& cur, int line_no) {
  current_ = CurrentMessage::kNone;
  std::uint64_t raw_id = 0;
  if (!cur.unsigned_integer(raw_id) || raw_id > 0xFFFFFFFFULL) {
    return fail(line_no, "BO_: expected a decimal message id after 'BO_'");
  }
  const std::string_view name = cur.identifier();
  if (name.empty()) return fail(line_no, "BO_: expected a message name after the id");
  const int nl = clip(name);
  if (!cur.accept(':')) return fail(line_no, "BO_ %.*s: expected ':' after the message name", nl, name.data());
  std::uint64_t length = 0;
  if (!cur.unsigned_integer(length) || length > kMaxDataBytes) {
    return fail(line_no, "BO_ %.*s: expected a length of 0..64 bytes after ':'", nl, name.data());
  }
  const std::string_view transmitter = cur.identifier();
  if (!cur.at_end()) return fail(line_no, "BO_ %.*s: unexpected text after the transmitter", nl, name.data());

  const auto id32 = static_cast<std::uint32_t>(raw_id);
  if (name == kIndependentSignalsName || (id32 & ~kDbcExtendedBit) == kIndependentSignalsId) {
    // Its SG_ lines describe no frame: they are read (a syntax error is still one) and dropped.
    warn(line_no, "BO_ %.*s holds signals of no frame (Vector's independent signals): skipped", nl, name.data());
    skipped_ids_.insert(id32);
    ++t_.skipped_messages;
    current_ = CurrentMessage::kDropped;
    return Status::kOk;
  }
  MessageDef m;
  if ((id32 & kDbcExtendedBit) != 0) {
    m.id = id32 & ~kDbcExtendedBit;
    m.extended = true;
    if (m.id > kMaxExtendedId) return fail(line_no, "BO_ %.*s: extended id above 0x1FFFFFFF", nl, name.data());
  } else {
    m.id = id32;
  }
  if (m.name.assign(name) != Status::kOk) return fail(line_no, "BO_: message name longer than %zu characters", kMaxDbcNameLength);
  if (!wanted(name)) {
    skipped_ids_.insert(id32);
    ++t_.skipped_messages;
    current_ = CurrentMessage::kDropped;
    return Status::kOk;
  }
  if (!m.extended && m.id > kMaxStandardId) {
    ++t_.nonconforming_ids;
    warn(line_no, "BO_ %.*s: id 0x%X is above 0x7FF without the extended bit 31: kept, never matches a frame", nl,
         name.data(), m.id);
  }
  if (t_.messages.size() >= kMaxDbcIndexedEntries) return fail(line_no, "more than %zu messages", kMaxDbcIndexedEntries);
  if (flight() && t_.messages.size() >= kMaxDbcMessages) {
    return fail(line_no, "more than %zu messages kept: configure fewer or raise CAIRN_MAX_DBC_MESSAGES", kMaxDbcMessages);
  }
  (void)m.transmitter.assign(transmitter.substr(0, kMaxDbcNameLength));
  m.length = static_cast<std::uint8_t>(length);
  m.first_signal = static_cast<std::uint16_t>(t_.signals.size());
  m.line = static_cast<std::uint32_t>(line_no);
  if (!by_id_.emplace(id32, static_cast<std::uint16_t>(t_.messages.size())).second) {
    return fail(line_no, "BO_ %.*s: id %u already used by another message", nl, name.data(), m.id);
  }
  t_.messages.push_back(m);
  current_ = CurrentMessage::kKept;
  return Status::kOk;
}

// The multiplexer indicator between a signal's name and ':' (M, m<k>, m<k>M or, with SG_MUL_VAL_, a bare m).
Status Parser::mux_indicator(LineCursor& cur, SignalDef& sig, bool& needs_ranges, int line_no) {
  needs_ranges = false;
  if (cur.peek() == ':') return Status::kOk;
  const std::string_view mux = cur.identifier();
  const int nl = clip(sig.name.view());
  if (mux == "M") {
    sig.mux = MuxRole::kSwitch;
    return Status::kOk;
  }
  if (mux.empty() || mux[0] != 'm') {
    return fail(line_no, "SG_ %.*s: expected ':' (or a multiplexer 'M' / 'm<value>') after the name", nl, sig.name.data());
  }
  std::string_view digits = mux.substr(1);
  sig.mux = MuxRole::kMultiplexed;
  if (!digits.empty() && digits.back() == 'M') {
    sig.mux = MuxRole::kMultiplexedSwitch;
    digits.remove_suffix(1);
  }
  if (digits.empty()) {  // the values come from SG_MUL_VAL_
    needs_ranges = true;
    return Status::kOk;
  }
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), sig.mux_value);
  if (r.ec != std::errc() || r.ptr != digits.data() + digits.size()) {
    return fail(line_no, "SG_ %.*s: expected 'M', 'm<value>' or 'm<value>M' before ':'", nl, sig.name.data());
  }
  return Status::kOk;
}

// SG_ <name> [mux] : <start>|<length>@<order><sign> (<factor>,<offset>) [<min>|<max>] "<unit>" <receivers>
Status Parser::signal_line(LineCursor& cur, int line_no) {
  if (current_ == CurrentMessage::kNone) return fail(line_no, "SG_ outside a message: expected a BO_ line before it");
  const std::string_view name = cur.identifier();
  if (name.empty()) return fail(line_no, "SG_: expected a signal name");
  const int nl = clip(name);
  SignalDef sig;
  if (sig.name.assign(name) != Status::kOk) return fail(line_no, "SG_ %.*s: name longer than %zu characters", nl, name.data(), kMaxDbcNameLength);
  bool needs_ranges = false;
  if (const Status s = mux_indicator(cur, sig, needs_ranges, line_no); !ok(s)) return s;
  if (!cur.accept(':')) return fail(line_no, "SG_ %.*s: expected ':' after the name", nl, name.data());
  std::uint64_t start = 0;
  std::uint64_t length = 0;
  if (!cur.unsigned_integer(start) || !cur.accept('|')) {
    return fail(line_no, "SG_ %.*s: expected '<start bit>|' after ':'", nl, name.data());
  }
  if (!cur.unsigned_integer(length) || !cur.accept('@')) {
    return fail(line_no, "SG_ %.*s: expected '<length>@' after the start bit", nl, name.data());
  }
  if (length < 1 || length > 64) return fail(line_no, "SG_ %.*s: length %llu: expected 1..64 bits", nl, name.data(), static_cast<unsigned long long>(length));
  if (start > 0xFFFF) return fail(line_no, "SG_ %.*s: start bit %llu: expected 0..511", nl, name.data(), static_cast<unsigned long long>(start));
  if (cur.accept('1')) {
    sig.order = ByteOrder::kIntel;
  } else if (cur.accept('0')) {
    sig.order = ByteOrder::kMotorola;
  } else {
    return fail(line_no, "SG_ %.*s: expected byte order '@1' (Intel) or '@0' (Motorola)", nl, name.data());
  }
  if (cur.accept('+')) {
    sig.type = ValueType::kUnsigned;
  } else if (cur.accept('-')) {
    sig.type = ValueType::kSigned;
  } else {
    return fail(line_no, "SG_ %.*s: expected '+' (unsigned) or '-' (signed) after the byte order", nl, name.data());
  }
  if (!cur.accept('(') || !cur.real(sig.factor) || !cur.accept(',') || !cur.real(sig.offset) || !cur.accept(')')) {
    return fail(line_no, "SG_ %.*s: expected '(<factor>,<offset>)'", nl, name.data());
  }
  if (!cur.accept('[') || !cur.real(sig.minimum) || !cur.accept('|') || !cur.real(sig.maximum) || !cur.accept(']')) {
    return fail(line_no, "SG_ %.*s: expected '[<min>|<max>]'", nl, name.data());
  }
  std::string_view unit;
  if (!cur.quoted(unit)) return fail(line_no, "SG_ %.*s: expected a quoted unit \"...\" after [min|max]", nl, name.data());
  if (sig.unit.assign(unit.substr(0, kMaxDbcUnitLength)) != Status::kOk || unit.size() > kMaxDbcUnitLength) {
    warn(line_no, "SG_ %.*s: unit of %zu characters truncated to %zu: \"%s\"", nl, name.data(), unit.size(),
         kMaxDbcUnitLength, sig.unit.c_str());
  }
  // The receivers (comma-separated node names) are not needed for decoding.
  if (current_ == CurrentMessage::kDropped) return Status::kOk;

  MessageDef& m = t_.messages.back();
  sig.start_bit = static_cast<std::uint16_t>(start);
  sig.length = static_cast<std::uint8_t>(length);
  std::uint64_t last_byte = 0;
  if (sig.order == ByteOrder::kIntel) {
    last_byte = (start + length - 1) / 8;
  } else {
    // Motorola: the start bit is the MSB; walking towards the LSB runs down a byte then to the next byte.
    const std::uint64_t msb_linear = (start / 8) * 8 + (7 - start % 8);
    last_byte = (msb_linear + length - 1) / 8;
  }
  if (last_byte >= m.length) {
    sig.decodable = false;
    warn(line_no, "SG_ %.*s: bits reach byte %llu of the %u-byte message %s: kept, never decoded", nl, name.data(),
         static_cast<unsigned long long>(last_byte), static_cast<unsigned>(m.length), m.name.c_str());
  }
  if (t_.find_signal(m, name) >= 0) {
    return fail(line_no, "SG_ %.*s: signal defined twice in message %s", nl, name.data(), m.name.c_str());
  }
  if (sig.mux == MuxRole::kSwitch && m.mux_switch < 0) m.mux_switch = static_cast<std::int32_t>(t_.signals.size());
  if (flight() && t_.signals.size() >= kMaxDbcSignals) {
    return fail(line_no, "more than %zu signals kept: configure fewer messages or raise CAIRN_MAX_DBC_SIGNALS", kMaxDbcSignals);
  }
  if (t_.signals.size() >= kMaxDbcIndexedEntries) return fail(line_no, "more than %zu signals", kMaxDbcIndexedEntries);
  if (flight() && m.signal_count >= kMaxSignalsPerMessage) {
    return fail(line_no, "message %s has more than %zu signals: raise kMaxSignalsPerMessage", m.name.c_str(), kMaxSignalsPerMessage);
  }
  if (needs_ranges) bare_mux_.push_back({static_cast<std::uint32_t>(t_.signals.size()), line_no});
  sig.message = static_cast<std::uint16_t>(t_.messages.size() - 1);
  t_.signals.push_back(sig);
  ++m.signal_count;
  return Status::kOk;
}

// The kept message a statement refers to by id, or null (with a warning when the DBC defines no such message).
MessageDef* Parser::referenced_message(std::uint64_t raw_id, const char* statement, int line) {
  const auto id32 = static_cast<std::uint32_t>(raw_id);
  const auto it = by_id_.find(id32);
  if (it != by_id_.end()) return &t_.messages[it->second];
  if (skipped_ids_.count(id32) == 0) {
    warn(line, "%s refers to id %llu, which no BO_ defines: ignored", statement, static_cast<unsigned long long>(raw_id));
  }
  return nullptr;
}

// The signal `name` of m, or null with a warning.
SignalDef* Parser::referenced_signal(const MessageDef& m, std::string_view name, const char* statement, int line) {
  const int index = t_.find_signal(m, name);
  if (index >= 0) return &t_.signals[static_cast<std::size_t>(index)];
  warn(line, "%s refers to signal '%.*s', which message %s does not have: ignored", statement, clip(name), name.data(),
       m.name.c_str());
  return nullptr;
}

// SIG_VALTYPE_ <id> <signal> : <0|1|2>
Status Parser::valtype_statement(LineCursor& cur, int line_no) {
  std::uint64_t raw_id = 0;
  std::uint64_t kind = 0;
  if (!cur.unsigned_integer(raw_id)) return fail(line_no, "SIG_VALTYPE_: expected a message id");
  const std::string_view name = cur.identifier();
  if (name.empty() || !cur.accept(':') || !cur.unsigned_integer(kind) || !cur.at_end() || kind > 2) {
    return fail(line_no, "SIG_VALTYPE_: expected '<id> <signal> : <0|1|2>;'");
  }
  MessageDef* m = referenced_message(raw_id, "SIG_VALTYPE_", line_no);
  if (m == nullptr) return Status::kOk;
  SignalDef* sig = referenced_signal(*m, name, "SIG_VALTYPE_", line_no);
  if (sig == nullptr || kind == 0) return Status::kOk;
  if ((kind == 1 && sig->length != 32) || (kind == 2 && sig->length != 64)) {
    return fail(line_no, "SIG_VALTYPE_ %s: expected 1 with a 32-bit or 2 with a 64-bit signal", sig->name.c_str());
  }
  sig->type = kind == 1 ? ValueType::kFloat32 : ValueType::kFloat64;
  return Status::kOk;
}

// VAL_ <id> <signal> <value> "<text>" ...   (VAL_ <environment variable> ... describes no signal: skipped)
Status Parser::value_statement(LineCursor& cur, int line_no) {
  std::uint64_t raw_id = 0;
  if (!cur.unsigned_integer(raw_id)) return Status::kOk;
  const std::string_view name = cur.identifier();
  if (name.empty()) return fail(line_no, "VAL_: expected a signal name after the message id");
  MessageDef* m = referenced_message(raw_id, "VAL_", line_no);
  SignalDef* sig = m == nullptr ? nullptr : referenced_signal(*m, name, "VAL_", line_no);
  const auto signal = sig == nullptr ? 0U : static_cast<std::uint32_t>(sig - t_.signals.data());
  while (!cur.at_end()) {
    double value = 0.0;
    std::string_view text;
    if (!cur.real(value) || !cur.quoted(text)) {
      return fail(line_no, "VAL_ %.*s: expected pairs of <value> \"<text>\"", clip(name), name.data());
    }
    if (!(std::fabs(value) < 9.0e18) || value != std::trunc(value)) {
      warn(line_no, "VAL_ %.*s: value %g is not an integer: ignored", clip(name), name.data(), value);
      continue;
    }
    if (sig != nullptr) value_entries_.push_back({signal, static_cast<std::int64_t>(value), std::string(text)});
  }
  return Status::kOk;
}

// BA_ "GenMsgCycleTime" BO_ <id> <ms>   (every other attribute is skipped). A cycle time does not change what a
// frame decodes to, so one that cannot be read is a warning, not an error.
Status Parser::attribute_statement(LineCursor& cur, int line_no) {
  std::string_view attribute;
  if (!cur.quoted(attribute)) {
    warn(line_no, "BA_ without a quoted attribute name: ignored");
    return Status::kOk;
  }
  if (attribute != "GenMsgCycleTime" || cur.identifier() != "BO_") return Status::kOk;
  std::uint64_t raw_id = 0;
  double ms = 0.0;
  if (!cur.unsigned_integer(raw_id) || !cur.real(ms) || !cur.at_end() || !(ms >= 0.0) || ms > 4.0e9) {
    warn(line_no, "BA_ \"GenMsgCycleTime\": expected 'BO_ <id> <milliseconds>;': ignored");
    return Status::kOk;
  }
  MessageDef* m = referenced_message(raw_id, "BA_ \"GenMsgCycleTime\"", line_no);
  if (m != nullptr) m->cycle_time_ms = static_cast<std::uint32_t>(ms);  // truncated, as canmatrix reads it
  return Status::kOk;
}

// SG_MUL_VAL_ <id> <signal> <switch> <low>-<high>[, <low>-<high> ...]
Status Parser::mux_ranges_statement(LineCursor& cur, int line_no) {
  std::uint64_t raw_id = 0;
  if (!cur.unsigned_integer(raw_id)) return fail(line_no, "SG_MUL_VAL_: expected a message id");
  const std::string_view name = cur.identifier();
  const std::string_view switch_name = cur.identifier();
  if (name.empty() || switch_name.empty()) return fail(line_no, "SG_MUL_VAL_: expected '<id> <signal> <switch> <low>-<high>, ...;'");
  std::vector<MuxRange> ranges;
  do {
    MuxRange r;
    if (!cur.unsigned_integer(r.low) || !cur.accept('-') || !cur.unsigned_integer(r.high) || r.high < r.low) {
      return fail(line_no, "SG_MUL_VAL_ %.*s: expected switch value ranges '<low>-<high>, ...'", clip(name), name.data());
    }
    ranges.push_back(r);
  } while (cur.accept(','));
  if (!cur.at_end()) return fail(line_no, "SG_MUL_VAL_ %.*s: unexpected text after the ranges", clip(name), name.data());
  MessageDef* m = referenced_message(raw_id, "SG_MUL_VAL_", line_no);
  if (m == nullptr) return Status::kOk;
  const int signal = t_.find_signal(*m, name);
  const int sw = t_.find_signal(*m, switch_name);
  if (signal < 0 || sw < 0) {
    return fail(line_no, "SG_MUL_VAL_: message %s has no signal '%.*s'", m->name.c_str(),
                signal < 0 ? clip(name) : clip(switch_name), signal < 0 ? name.data() : switch_name.data());
  }
  SignalDef& s = t_.signals[static_cast<std::size_t>(signal)];
  SignalDef& switch_sig = t_.signals[static_cast<std::size_t>(sw)];
  const auto bare = std::find_if(bare_mux_.begin(), bare_mux_.end(),
                                 [&](const BareMux& b) { return b.signal == static_cast<std::uint32_t>(sw); });
  if (bare != bare_mux_.end() && switch_sig.mux == MuxRole::kMultiplexed && switch_sig.mux_switch < 0) {
    // A switch written as a bare 'm' (vw_pq.dbc's MO2_Mp_Code): the SG_MUL_VAL_ lines say what it is.
    warn(bare->line, "SG_ %s: 'm' without a value is the switch SG_MUL_VAL_ names at line %d: taken as 'M'",
         switch_sig.name.c_str(), line_no);
    switch_sig.mux = MuxRole::kSwitch;
    if (m->mux_switch < 0) m->mux_switch = sw;
    bare_mux_.erase(bare);
  }
  if (!is_multiplexed(s.mux) || !is_switch(switch_sig.mux)) {
    return fail(line_no, "SG_MUL_VAL_ %s: expected a multiplexed signal (m...) and a switch (M or m<k>M) of %s",
                s.name.c_str(), m->name.c_str());
  }
  if (s.mux_switch >= 0 && s.mux_switch != sw) {
    return fail(line_no, "SG_MUL_VAL_ %s: a second switch for the signal", s.name.c_str());
  }
  s.mux_switch = sw;
  for (const MuxRange& r : ranges) range_entries_.push_back({static_cast<std::uint32_t>(signal), r});
  return Status::kOk;
}

}  // namespace cairn::odometry::detail

namespace cairn::odometry {

Status parse_dbc(std::string_view text, DbcTables& out, DbcParseError& error, const DbcParseOptions& options) {
  error = DbcParseError{};
  detail::Parser parser(out, error, options);
  const Status s = parser.run(text);
  if (!ok(s)) out = DbcTables{};
  return s;
}

Status load_dbc(const char* path, DbcTables& out, DbcParseError& error, const DbcParseOptions& options) {
  error = DbcParseError{};
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    out = DbcTables{};
    std::snprintf(error.message.data(), error.message.size(), "cannot open DBC file '%s'", path);
    return Status::kConfig;
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_dbc(text.str(), out, error, options);
}

}  // namespace cairn::odometry
