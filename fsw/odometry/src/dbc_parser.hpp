#pragma once
// The DBC parser's state, shared by its files: dbc_line_cursor.cpp cuts tokens, dbc_parse.cpp reads the
// statements, dbc_tables_finish.cpp resolves multiplexing and value tables and sizes the tables. Init-time only.
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "cairn/odometry/dbc.hpp"

namespace cairn::odometry::detail {

bool is_space(char c);
bool is_ident_char(char c);

// A cursor over one statement, producing the DBC's tokens.
class LineCursor {
 public:
  explicit LineCursor(std::string_view s) : s_(s) {}
  void skip_space();
  bool at_end();
  char peek();
  bool accept(char c);
  std::string_view identifier();
  std::string_view number_text();  // digits, sign, point, exponent
  bool unsigned_integer(std::uint64_t& v);
  bool real(double& v);
  bool quoted(std::string_view& out);
  [[nodiscard]] std::string_view rest() const { return s_.substr(pos_); }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
};

class Parser {
 public:
  Parser(DbcTables& out, DbcParseError& error, const DbcParseOptions& options)
      : t_(out), error_(error), options_(options), configured_found_(options.messages.size(), false) {}

  Status run(std::string_view text);

 private:
  enum class CurrentMessage : std::uint8_t { kNone, kKept, kDropped };
  struct BareMux {
    std::uint32_t signal = 0;
    int line = 0;
  };
  struct ValueEntry {
    std::uint32_t signal = 0;
    std::int64_t value = 0;
    std::string text;
  };
  struct RangeEntry {
    std::uint32_t signal = 0;
    MuxRange range;
  };

  Status fail(int line, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  void warn(int line, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  [[nodiscard]] bool flight() const { return options_.sizing == DbcSizing::kFlightMaxima; }
  bool wanted(std::string_view name);

  Status line_of_text(std::string_view line, int line_no);
  Status collect(std::string_view text);
  Status complete_statement();
  Status message_line(LineCursor& cur, int line_no);
  Status mux_indicator(LineCursor& cur, SignalDef& sig, bool& needs_ranges, int line_no);
  Status signal_line(LineCursor& cur, int line_no);
  MessageDef* referenced_message(std::uint64_t raw_id, const char* statement, int line);
  SignalDef* referenced_signal(const MessageDef& m, std::string_view name, const char* statement, int line);
  Status valtype_statement(LineCursor& cur, int line_no);
  Status value_statement(LineCursor& cur, int line_no);
  Status attribute_statement(LineCursor& cur, int line_no);
  Status mux_ranges_statement(LineCursor& cur, int line_no);

  // dbc_tables_finish.cpp
  Status finish();
  Status resolve_multiplexing();
  void pack_ranges();
  void pack_values();
  Status sort_lookup();

  DbcTables& t_;
  DbcParseError& error_;
  const DbcParseOptions& options_;
  std::vector<bool> configured_found_;
  CurrentMessage current_ = CurrentMessage::kNone;
  bool in_list_ = false;  // inside the NS_ or BU_ list, whose entries are lone names on their own lines
  std::string list_keyword_;
  bool pending_ = false;  // a statement is being collected up to its ';'
  bool in_string_ = false;
  std::string pending_keyword_;
  std::string pending_text_;
  int pending_line_ = 0;
  std::unordered_map<std::uint32_t, std::uint16_t> by_id_;  // the DBC's id (bit 31 = extended) -> kept message
  std::unordered_set<std::uint32_t> skipped_ids_;
  std::vector<BareMux> bare_mux_;
  std::vector<ValueEntry> value_entries_;
  std::vector<RangeEntry> range_entries_;
};

}  // namespace cairn::odometry::detail
