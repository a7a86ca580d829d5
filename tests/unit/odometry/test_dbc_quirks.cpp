// Specification of what the DBC parser does with real-world files: the quirks it accepts with a warning, the
// message-level statements it reads (value tables, cycle times, extended multiplexing), the flight filter to
// the configured messages, and ground tables sized to the file.
#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "cairn/odometry/dbc.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/shared_data.hpp"

namespace cairn::odometry {
namespace {

struct Parsed {
  Status status = Status::kOk;
  std::unique_ptr<DbcTables> tables = std::make_unique<DbcTables>();
  DbcParseError error;
  std::vector<DbcWarning> warnings;

  [[nodiscard]] bool warned(int line, std::string_view fragment) const {
    for (const DbcWarning& w : warnings) {
      if (w.line == line && w.message.find(fragment) != std::string::npos) return true;
    }
    return false;
  }
};

Parsed parse(const std::string& text, DbcParseOptions options = {}) {
  Parsed p;
  options.warnings = &p.warnings;
  p.status = parse_dbc(text, *p.tables, p.error, options);
  return p;
}

#define ASSERT_PARSED(p) ASSERT_EQ((p).status, Status::kOk) << (p).error.line << ": " << (p).error.message.data()

std::string dump(const Parsed& p) {
  std::string s;
  for (const DbcWarning& w : p.warnings) s += std::to_string(w.line) + ": " + w.message + "\n";
  return s;
}

TEST(DbcQuirks, TheNsAndBuListsAreIgnoredWhateverTheyHold) {
  const Parsed p = parse(
      "VERSION \"\"\n"          // 1
      "NS_ :\n"                 // 2
      "\tNS_DESC_\n"            // 3
      "NEO\n"                   // 4: not a keyword (tesla_can.dbc)
      "\n"                      // 5
      "BS_:\n"                  // 6
      "BU_:\n"                  // 7
      "\tNEO\n"                 // 8: the node list on its own lines
      "\tMCU\n"                 // 9
      "BO_ 1 A: 1 NEO\n"        // 10
      " SG_ X : 0|8@1+ (1,0) [0|0] \"\" MCU\n");
  ASSERT_PARSED(p);
  EXPECT_EQ(p.tables->message_count, 1U);
  EXPECT_TRUE(p.warned(4, "NS_")) << dump(p);
  EXPECT_EQ(p.warnings.size(), 1U) << dump(p);
}

TEST(DbcQuirks, AStatementWithoutItsSemicolonEndsWhereTheNextBegins) {
  const Parsed p = parse(
      "BO_ 1 A: 8 ECU\n"                                      // 1
      " SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\n"                  // 2
      "VAL_ 1 X 0 \"off\" 1 \"on\"\n"                         // 3: no ';' (toyota_radar_dsu_tssp.dbc)
      "CM_ \"Front target\"\n"                                // 4: no ';' either
      "BO_ 2 B: 8 ECU\n"                                      // 5
      " SG_ Y : 0|8@1+ (1,0) [0|0] \"\" T\n"                  // 6
      "VAL_ 2 Y 3 \"three\"");                                // 7: nor at the end of the file
  ASSERT_PARSED(p);
  EXPECT_EQ(p.tables->message_count, 2U);
  EXPECT_TRUE(p.warned(3, "taken as ended before line 4")) << dump(p);
  EXPECT_TRUE(p.warned(4, "taken as ended before line 5")) << dump(p);
  EXPECT_TRUE(p.warned(7, "end of the file")) << dump(p);
  const SignalDef& x = p.tables->signals[0];
  ASSERT_EQ(x.value_count, 2U);
  EXPECT_EQ(p.tables->text_of(p.tables->values_of(x)[1]), "on");
  ASSERT_EQ(p.tables->signals[1].value_count, 1U);
}

TEST(DbcQuirks, ALongUnitIsTruncatedWithAWarning) {
  const std::string unit = "4 directional, 2 volume control & 2 phone buttons";
  const Parsed p = parse("BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"" + unit + "\" T\n");
  ASSERT_PARSED(p);
  EXPECT_EQ(p.tables->signals[0].unit.view(), unit.substr(0, kMaxDbcUnitLength));
  EXPECT_TRUE(p.warned(2, "truncated")) << dump(p);
}

TEST(DbcQuirks, ASignalPastItsMessageIsKeptButNeverDecoded) {
  const Parsed p = parse(
      "BO_ 1 A: 2 ECU\n"
      " SG_ IN : 0|8@1+ (1,0) [0|0] \"\" T\n"
      " SG_ INTEL_OUT : 8|16@1+ (1,0) [0|0] \"\" T\n"
      " SG_ MOTOROLA_OUT : 15|10@0+ (1,0) [0|0] \"\" T\n");
  ASSERT_PARSED(p);
  ASSERT_EQ(p.tables->signal_count, 3U);
  EXPECT_TRUE(p.tables->signals[0].decodable);
  EXPECT_FALSE(p.tables->signals[1].decodable);
  EXPECT_FALSE(p.tables->signals[2].decodable);
  EXPECT_TRUE(p.warned(3, "never decoded")) << dump(p);
  EXPECT_TRUE(p.warned(4, "never decoded")) << dump(p);
  hal::CanFrame f{};
  f.id = 1;
  f.len = 2;
  f.data[0] = 0x5A;
  std::array<DecodedSignal, 4> out{};
  std::size_t count = 0;
  ASSERT_EQ(decode_frame(*p.tables, f, out, count), Status::kOk);
  ASSERT_EQ(count, 1U);
  EXPECT_EQ(out[0].raw, 0x5AU);
  const SignalValue v{1, 3.0};
  EXPECT_EQ(encode_frame(*p.tables, p.tables->messages[0], {&v, 1}, f), Status::kInvalidInput);
}

TEST(DbcQuirks, TheIndependentSignalsPseudoMessageIsSkippedWithEitherId) {
  for (const char* id : {"3221225472", "1073741824"}) {  // 0xC0000000 (Vector) and 0x40000000 (FORD_CADS.dbc)
    const Parsed p = parse(std::string("BO_ ") + id + " VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
                           " SG_ ORPHAN : 0|8@1+ (1,0) [0|0] \"\" Vector__XXX\n"
                           "BO_ 1 A: 1 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\n"
                           "VAL_ " + id + " ORPHAN 0 \"zero\" ;\n");
    ASSERT_PARSED(p);
    EXPECT_EQ(p.tables->message_count, 1U) << id;
    EXPECT_EQ(p.tables->signal_count, 1U) << id;
    EXPECT_TRUE(p.warned(1, "skipped")) << dump(p);
    EXPECT_EQ(p.warnings.size(), 1U) << "a VAL_ of the skipped message is no surprise: " << dump(p);
  }
}

TEST(DbcQuirks, ValueTablesAndCycleTimesAreRead) {
  const Parsed p = parse(
      "BO_ 2147483905 A: 8 ECU\n"
      " SG_ GEAR : 0|3@1+ (1,0) [0|7] \"\" T\n"
      " SG_ TORQUE : 8|16@1- (1,0) [0|0] \"\" T\n"
      "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n"
      "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
      "BA_ \"GenMsgCycleTime\" BO_ 2147483905 20;\n"
      "BA_ \"GenSigStartValue\" SG_ 2147483905 GEAR 1;\n"
      "VAL_ 2147483905 GEAR 3 \"Park\" 0 \"Drive; Low\" 1 \"Escaped \\\" quote\" ;\n"
      "VAL_ 2147483905 TORQUE -4096 \"SNA\" ;\n");
  ASSERT_PARSED(p);
  const MessageDef* m = p.tables->find(0x101, true);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->cycle_time_ms, 20U);
  const SignalDef& gear = p.tables->signals[0];
  ASSERT_EQ(gear.value_count, 3U);
  const auto values = p.tables->values_of(gear);
  EXPECT_EQ(values[0].value, 0);
  EXPECT_EQ(p.tables->text_of(values[0]), "Drive; Low");
  EXPECT_EQ(p.tables->text_of(values[1]), "Escaped \\\" quote");
  EXPECT_EQ(values[2].value, 3);
  EXPECT_EQ(p.tables->text_of(values[2]), "Park");
  ASSERT_EQ(p.tables->signals[1].value_count, 1U);
  EXPECT_EQ(p.tables->values_of(p.tables->signals[1])[0].value, -4096);
  EXPECT_TRUE(p.warnings.empty()) << dump(p);
}

// Switch S (M) selects T (m1M) for S = 1; T selects X for T in 2..3 or 7 and Y for T = 4; Z is m1 of S.
constexpr const char* kExtendedMux =
    "BO_ 5 EXT: 8 ECU\n"
    " SG_ S M : 0|8@1+ (1,0) [0|0] \"\" T\n"
    " SG_ X m2 : 16|8@1+ (1,0) [0|0] \"\" T\n"
    " SG_ T m1M : 8|8@1+ (1,0) [0|0] \"\" T\n"
    " SG_ Y m4 : 24|8@1+ (1,0) [0|0] \"\" T\n"
    " SG_ Z m1 : 32|8@1+ (1,0) [0|0] \"\" T\n"
    "SG_MUL_VAL_ 5 T S 1-1;\n"
    "SG_MUL_VAL_ 5 X T 2-3, 7-7;\n"
    "SG_MUL_VAL_ 5 Y T 4-4;\n";

std::vector<std::string> decoded_names(const DbcTables& t, std::array<std::uint8_t, 8> data) {
  hal::CanFrame f{};
  f.id = 5;
  f.len = 8;
  f.data = {};
  std::copy(data.begin(), data.end(), f.data.begin());
  std::array<DecodedSignal, 8> out{};
  std::size_t count = 0;
  EXPECT_EQ(decode_frame(t, f, out, count), Status::kOk);
  std::vector<std::string> names;
  for (std::size_t i = 0; i < count; ++i) names.emplace_back(t.signals[out[i].signal].name.view());
  return names;
}

TEST(DbcQuirks, ExtendedMultiplexingDecodesASignalOnlyWhenEverySwitchAboveSelectsIt) {
  const Parsed p = parse(kExtendedMux);
  ASSERT_PARSED(p);
  const DbcTables& t = *p.tables;
  EXPECT_EQ(t.signals[2].mux, MuxRole::kMultiplexedSwitch);
  EXPECT_EQ(t.signals[1].mux_switch, 2);
  ASSERT_EQ(t.signals[1].mux_range_count, 2U);
  EXPECT_EQ(t.mux_ranges_of(t.signals[1])[1].low, 7U);
  using V = std::vector<std::string>;
  EXPECT_EQ(decoded_names(t, {1, 3, 0, 0, 0, 0, 0, 0}), (V{"S", "X", "T", "Z"}));
  EXPECT_EQ(decoded_names(t, {1, 7, 0, 0, 0, 0, 0, 0}), (V{"S", "X", "T", "Z"}));
  EXPECT_EQ(decoded_names(t, {1, 4, 0, 0, 0, 0, 0, 0}), (V{"S", "T", "Y", "Z"}));
  EXPECT_EQ(decoded_names(t, {1, 5, 0, 0, 0, 0, 0, 0}), (V{"S", "T", "Z"}));
  EXPECT_EQ(decoded_names(t, {0, 3, 0, 0, 0, 0, 0, 0}), (V{"S"})) << "T is not selected, so neither is X";
}

TEST(DbcQuirks, ABareMWhichSgMulValNamesAsASwitchIsTakenAsTheSwitch) {
  const Parsed p = parse(
      "BO_ 648 Motor_2: 8 ECU\n"
      " SG_ MO2_Mp_Code m : 6|2@1+ (1,0) [0|3] \"\" T\n"  // vw_pq.dbc
      " SG_ MO2_Getr_Code m2 : 0|6@1+ (1,0) [0|63] \"\" T\n"
      "SG_MUL_VAL_ 648 MO2_Getr_Code MO2_Mp_Code 2-2;\n");
  ASSERT_PARSED(p);
  EXPECT_EQ(p.tables->signals[0].mux, MuxRole::kSwitch);
  EXPECT_EQ(p.tables->messages[0].mux_switch, 0);
  EXPECT_TRUE(p.warned(2, "taken as 'M'")) << dump(p);
}

TEST(DbcQuirks, FlightTablesHoldOnlyTheConfiguredMessages) {
  std::string text;
  for (std::size_t i = 0; i < 3 * kMaxDbcMessages; ++i) {
    text += "BO_ " + std::to_string(i + 1) + " M" + std::to_string(i) + ": 8 ECU\n";
    for (int s = 0; s < 8; ++s) {
      text += " SG_ S" + std::to_string(s) + " : " + std::to_string(8 * s) + "|8@1+ (1,0) [0|0] \"\" T\n";
    }
    text += "VAL_ " + std::to_string(i + 1) + " S0 0 \"zero\";\n";
  }
  const std::array<std::string_view, 2> wanted{"M300", "M7"};
  DbcParseOptions options;
  options.messages = wanted;
  const Parsed p = parse(text, options);
  ASSERT_PARSED(p);
  ASSERT_EQ(p.tables->message_count, 2U);
  EXPECT_EQ(p.tables->signal_count, 16U);
  EXPECT_EQ(p.tables->skipped_messages, 3 * kMaxDbcMessages - 2);
  ASSERT_NE(p.tables->find("M300"), nullptr);
  EXPECT_EQ(p.tables->find(301, false), p.tables->find("M300"));
  EXPECT_EQ(p.tables->find("M8"), nullptr);
  EXPECT_EQ(p.tables->values.size(), 2U);
  EXPECT_TRUE(p.warnings.empty()) << dump(p);

  const Parsed all = parse(text);
  EXPECT_EQ(all.status, Status::kConfig) << "the whole file exceeds the flight maxima";
  EXPECT_NE(std::string(all.error.message.data()).find("CAIRN_MAX_DBC_MESSAGES"), std::string::npos);
  DbcParseOptions whole;
  whole.sizing = DbcSizing::kWholeFile;
  const Parsed ground = parse(text, whole);
  ASSERT_PARSED(ground);
  EXPECT_EQ(ground.tables->message_count, 3 * kMaxDbcMessages);
  EXPECT_EQ(ground.tables->signal_count, 24 * kMaxDbcMessages);
  EXPECT_EQ(ground.tables->messages.capacity(), ground.tables->message_count) << "sized to the file";
}

TEST(DbcQuirks, AConfiguredMessageMissingFromTheDbcIsAnErrorNamingIt) {
  const std::array<std::string_view, 2> wanted{"A", "WHEEL_ENCODERS"};
  DbcParseOptions options;
  options.messages = wanted;
  const Parsed p = parse("BO_ 1 A: 1 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\n", options);
  EXPECT_EQ(p.status, Status::kConfig);
  EXPECT_NE(std::string(p.error.message.data()).find("'WHEEL_ENCODERS'"), std::string::npos) << p.error.message.data();
  EXPECT_EQ(p.tables->message_count, 0U);
}

// Cycle times that cannot be read are ignored the same way: they change no decoding.
TEST(DbcQuirks, StatementsNamingUndefinedMessagesOrSignalsAreIgnoredWithAWarning) {
  const Parsed p = parse(
      "BO_ 1 A: 8 ECU\n"
      " SG_ X : 0|32@1+ (1,0) [0|0] \"\" T\n"
      "VAL_ 9 X 0 \"zero\" ;\n"
      "VAL_ 1 NOPE 0 \"zero\" ;\n"
      "SIG_VALTYPE_ 1 NOPE : 1;\n"
      "BA_ \"GenMsgCycleTime\" BO_ 9 10;\n"
      "BA_ GenMsgCycleTime BO_ 1 10;\n"
      "BA_ \"GenMsgCycleTime\" BO_ 1 -5;\n");
  ASSERT_PARSED(p);
  EXPECT_TRUE(p.warned(7, "quoted attribute name")) << dump(p);
  EXPECT_TRUE(p.warned(8, "milliseconds")) << dump(p);
  EXPECT_EQ(p.tables->messages[0].cycle_time_ms, 0U);
  EXPECT_TRUE(p.warned(3, "id 9")) << dump(p);
  EXPECT_TRUE(p.warned(4, "'NOPE'")) << dump(p);
  EXPECT_TRUE(p.warned(5, "'NOPE'")) << dump(p);
  EXPECT_TRUE(p.warned(6, "id 9")) << dump(p);
}

// ford_lincoln_base_pt.dbc (331 messages, 2,150 signals) is far beyond the flight maxima; kept to two of its
// messages it loads at init, and decoding their frames touches no heap.
TEST(DbcQuirks, ALargeVehicleDbcKeptToTwoMessagesLoadsAndDecodesWithoutTheHeap) {
  CAIRN_REQUIRE_SHARED_DATA(path, "dbc-corpus/ford_lincoln_base_pt.dbc");
  auto whole = std::make_unique<DbcTables>();
  DbcParseError err;
  EXPECT_EQ(load_dbc(path.c_str(), *whole, err), Status::kConfig) << "the whole file does not fit the flight maxima";
  const std::array<std::string_view, 2> wanted{"DTE_ECGtoHPCM", "Tire_Pressure_Data_FD1"};
  DbcParseOptions options;
  options.messages = wanted;
  auto tables = std::make_unique<DbcTables>();
  ASSERT_EQ(load_dbc(path.c_str(), *tables, err, options), Status::kOk) << err.line << ": " << err.message.data();
  ASSERT_EQ(tables->message_count, 2U);
  EXPECT_EQ(tables->skipped_messages, 329U);
  std::array<hal::CanFrame, 64> frames{};
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const MessageDef& m = tables->messages[i % 2];
    frames[i].id = m.id;
    frames[i].len = m.length;
    for (std::size_t b = 0; b < m.length; ++b) {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      frames[i].data[b] = static_cast<std::uint8_t>(state >> 56);
    }
  }
  std::array<DecodedSignal, kMaxSignalsPerMessage> out{};
  std::size_t decoded = 0;
  EXPECT_NO_HEAP({
    for (int round = 0; round < 100; ++round) {
      for (const hal::CanFrame& f : frames) {
        std::size_t count = 0;
        decoded += decode_frame(*tables, f, out, count) == Status::kOk ? count : 0;
      }
    }
  });
  EXPECT_EQ(decoded, 100U * 32U * (tables->messages[0].signal_count + tables->messages[1].signal_count));
}

}  // namespace
}  // namespace cairn::odometry
