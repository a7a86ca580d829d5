// Specification of the DBC parser (fsw/odometry/dbc.hpp): what it reads, what it skips, how it fails.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "cairn/odometry/dbc.hpp"
#include "cairn/test/shared_data.hpp"

namespace cairn::odometry {
namespace {

struct Parsed {
  Status status = Status::kOk;
  std::unique_ptr<DbcTables> tables = std::make_unique<DbcTables>();
  DbcParseError error;
};

Parsed parse(const std::string& text) {
  Parsed p;
  p.status = parse_dbc(text, *p.tables, p.error);
  return p;
}

constexpr const char* kHeader =
    "VERSION \"\"\n"
    "\n"
    "NS_ :\n"
    "    NS_DESC_\n"
    "    CM_\n"
    "    BA_DEF_\n"
    "\n"
    "BS_:\n"
    "\n"
    "BU_: ECU TOOL\n";

TEST(DbcParse, ReadsMessagesAndSignalFields) {
  const Parsed p = parse(std::string(kHeader) +
                         "BO_ 291 WHEEL: 8 ECU\n"
                         " SG_ SPEED : 7|16@0- (0.01,-5) [-300|300.5] \"km/h\" TOOL,ECU\n"
                         " SG_ FLAG : 16|1@1+ (1,0) [0|1] \"\" Vector__XXX\n"
                         "\n"
                         "BO_ 2147487744 EXT_MSG: 4 ECU\n"
                         " SG_ VALUE : 0|32@1+ (1E-3,+2.5e1) [0|4294967.295] \"m\" TOOL\n");
  ASSERT_EQ(p.status, Status::kOk) << p.error.line << ": " << p.error.message.data();
  ASSERT_EQ(p.tables->message_count, 2U);
  ASSERT_EQ(p.tables->signal_count, 3U);
  const MessageDef* wheel = p.tables->find(291, false);
  ASSERT_NE(wheel, nullptr);
  EXPECT_EQ(wheel->name.view(), "WHEEL");
  EXPECT_EQ(wheel->transmitter.view(), "ECU");
  EXPECT_EQ(wheel->length, 8);
  ASSERT_EQ(wheel->signal_count, 2);
  const SignalDef& speed = p.tables->signals_of(*wheel)[0];
  EXPECT_EQ(speed.name.view(), "SPEED");
  EXPECT_EQ(speed.start_bit, 7);
  EXPECT_EQ(speed.length, 16);
  EXPECT_EQ(speed.order, ByteOrder::kMotorola);
  EXPECT_EQ(speed.type, ValueType::kSigned);
  EXPECT_DOUBLE_EQ(speed.factor, 0.01);
  EXPECT_DOUBLE_EQ(speed.offset, -5.0);
  EXPECT_DOUBLE_EQ(speed.minimum, -300.0);
  EXPECT_DOUBLE_EQ(speed.maximum, 300.5);
  EXPECT_EQ(speed.unit.view(), "km/h");
  EXPECT_EQ(p.tables->signals_of(*wheel)[1].order, ByteOrder::kIntel);
  EXPECT_EQ(p.tables->signals_of(*wheel)[1].type, ValueType::kUnsigned);

  // Bit 31 of the DBC id marks a 29-bit id: 2147487744 = 0x80001000.
  EXPECT_EQ(p.tables->find(0x1000, false), nullptr);
  const MessageDef* ext = p.tables->find(0x1000, true);
  ASSERT_NE(ext, nullptr);
  EXPECT_TRUE(ext->extended);
  const SignalDef& value = p.tables->signals_of(*ext)[0];
  EXPECT_DOUBLE_EQ(value.factor, 1e-3);
  EXPECT_DOUBLE_EQ(value.offset, 25.0);
  EXPECT_EQ(p.tables->find("EXT_MSG"), ext);
  EXPECT_EQ(p.tables->find_signal(*ext, "VALUE"), static_cast<int>(ext->first_signal));
  EXPECT_EQ(p.tables->find_signal(*ext, "SPEED"), -1);
}

TEST(DbcParse, SkipsCommentsAttributesValueTablesAndMultiLineStrings) {
  const Parsed p = parse(std::string(kHeader) +
                         "VAL_TABLE_ Gears 0 \"P\" 1 \"R\" 2 \"N\" ;\n"
                         "BO_ 100 A: 2 ECU\n"
                         " SG_ X : 0|8@1+ (1,0) [0|255] \"\" TOOL\n"
                         "CM_ \"a comment that spans\n"
                         "BO_ 999 NOT_A_MESSAGE: 8 ECU\n"
                         "several lines; with a semicolon inside\";\n"
                         "CM_ SG_ 100 X \"signal comment\";\n"
                         "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n"
                         "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
                         "BA_ \"GenMsgCycleTime\" BO_ 100 10;\n"
                         "VAL_ 100 X 0 \"off\" 1 \"on\" ;\n"
                         "SIG_GROUP_ 100 G 1 : X;\n"
                         "BO_TX_BU_ 100 : ECU,TOOL;\n");
  ASSERT_EQ(p.status, Status::kOk) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.tables->message_count, 1U);
  EXPECT_EQ(p.tables->find(999, false), nullptr);
}

TEST(DbcParse, ReadsSimpleMultiplexing) {
  const Parsed p = parse(std::string(kHeader) +
                         "BO_ 500 MUXED: 8 ECU\n"
                         " SG_ MODE M : 0|4@1+ (1,0) [0|15] \"\" TOOL\n"
                         " SG_ A m0 : 8|16@1+ (1,0) [0|0] \"\" TOOL\n"
                         " SG_ B m1 : 8|16@1- (1,0) [0|0] \"\" TOOL\n"
                         " SG_ C : 56|8@1+ (1,0) [0|0] \"\" TOOL\n");
  ASSERT_EQ(p.status, Status::kOk) << p.error.line << ": " << p.error.message.data();
  const MessageDef* m = p.tables->find(500, false);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->mux_switch, static_cast<int>(m->first_signal));
  EXPECT_EQ(p.tables->signals_of(*m)[0].mux, MuxRole::kSwitch);
  EXPECT_EQ(p.tables->signals_of(*m)[1].mux, MuxRole::kMultiplexed);
  EXPECT_EQ(p.tables->signals_of(*m)[1].mux_value, 0U);
  EXPECT_EQ(p.tables->signals_of(*m)[2].mux_value, 1U);
  EXPECT_EQ(p.tables->signals_of(*m)[3].mux, MuxRole::kPlain);
}

TEST(DbcParse, ReadsFloatValueTypes) {
  const Parsed p = parse(std::string(kHeader) +
                         "BO_ 7 F: 8 ECU\n"
                         " SG_ S : 0|32@1- (1,0) [0|0] \"\" TOOL\n"
                         " SG_ D : 32|32@1- (1,0) [0|0] \"\" TOOL\n"
                         "SIG_VALTYPE_ 7 S : 1;\n");
  ASSERT_EQ(p.status, Status::kOk) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.tables->signals[0].type, ValueType::kFloat32);
  EXPECT_EQ(p.tables->signals[1].type, ValueType::kSigned);
}

TEST(DbcParse, DropsVectorIndependentSignals) {
  const Parsed p = parse(std::string(kHeader) +
                         "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
                         " SG_ ORPHAN : 0|8@1+ (1,0) [0|0] \"\" Vector__XXX\n"
                         "BO_ 1 A: 1 ECU\n"
                         " SG_ X : 0|8@1+ (1,0) [0|0] \"\" TOOL\n");
  ASSERT_EQ(p.status, Status::kOk) << p.error.line << ": " << p.error.message.data();
  EXPECT_EQ(p.tables->message_count, 1U);
  EXPECT_EQ(p.tables->signal_count, 1U);
}

struct BadLine {
  const char* text;
  int line;            // the line the error must name
  const char* expect;  // a fragment of the message
};

TEST(DbcParse, BadLinesGiveTheirLineNumberAndWhatWasExpected) {
  // kHeader has 10 lines, so the first line after it is line 11.
  const BadLine cases[] = {
      {"BO_ x A: 8 ECU\n", 11, "decimal message id"},
      {"BO_ 1 A 8 ECU\n", 11, "':'"},
      {"BO_ 1 A: 65 ECU\n", 11, "0..64"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@2+ (1,0) [0|0] \"\" T\n", 12, "byte order"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1* (1,0) [0|0] \"\" T\n", 12, "unsigned"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|0@1+ (1,0) [0|0] \"\" T\n", 12, "1..64"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|65@1+ (1,0) [0|0] \"\" T\n", 12, "1..64"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1;0) [0|0] \"\" T\n", 12, "(<factor>,<offset>)"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0,0] \"\" T\n", 12, "[<min>|<max>]"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] T\n", 12, "quoted unit"},
      {"BO_ 1 A: 8 ECU\n SG_ X 0|8@1+ (1,0) [0|0] \"\" T\n", 12, "':'"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\n SG_ X : 8|8@1+ (1,0) [0|0] \"\" T\n", 13, "twice"},
      {" SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\n", 11, "BO_ line before"},
      {"BO_ 1 A: 8 ECU\nCM_ \"x\";\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\n", 13, "BO_ line before"},
      {"BO_ 1 A: 8 ECU\nBO_ 1 B: 8 ECU\n", 12, "already used"},
      {"B0_ 1 A: 8 ECU\n", 11, "unknown keyword"},
      {"BO_ 1 A: 8 ECU\n SG_ X m1M : 0|8@1+ (1,0) [0|0] \"\" T\n", 11, "no multiplexer switch"},
      {"BO_ 1 A: 8 ECU\n SG_ M1 M : 0|8@1+ (1,0) [0|0] \"\" T\n SG_ M2 M : 8|8@1+ (1,0) [0|0] \"\" T\n"
       " SG_ X m1 : 16|8@1+ (1,0) [0|0] \"\" T\n", 11, "needs an SG_MUL_VAL_"},
      {"BO_ 1 A: 8 ECU\n SG_ M1 M : 0|8@1+ (1,0) [0|0] \"\" T\n SG_ X m : 16|8@1+ (1,0) [0|0] \"\" T\n", 13,
       "needs an SG_MUL_VAL_"},
      {"BO_ 1 A: 8 ECU\n SG_ M1 M : 0|8@1+ (1,0) [0|0] \"\" T\n SG_ X m1 : 16|8@1+ (1,0) [0|0] \"\" T\n"
       "SG_MUL_VAL_ 1 X NOPE 1-1;\n", 14, "no signal 'NOPE'"},
      {"BO_ 1 A: 8 ECU\n SG_ M1 M : 0|8@1+ (1,0) [0|0] \"\" T\n SG_ X m1 : 16|8@1+ (1,0) [0|0] \"\" T\n"
       "SG_MUL_VAL_ 1 X M1 3-1;\n", 14, "ranges"},
      {"BO_ 1 A: 8 ECU\n SG_ A m1M : 0|8@1+ (1,0) [0|0] \"\" T\n SG_ B m1M : 8|8@1+ (1,0) [0|0] \"\" T\n"
       "SG_MUL_VAL_ 1 A B 1-1;\nSG_MUL_VAL_ 1 B A 1-1;\n", 11, "loop"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\nVAL_ 1 X 0 \"a\" 1;\n", 13, "pairs"},
      {"BO_ 1 A: 8 ECU\n SG_ X m3 : 0|8@1+ (1,0) [0|0] \"\" T\n", 11, "no multiplexer switch"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\nSIG_VALTYPE_ 1 X : 1;\n", 13, "32-bit"},
      {"CM_ \"never closed;\n\n", 11, "never ends"},
      {"BO_ 1 A: 8 ECU\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" T\nVAL_ 1 X 0 \"open\n", 13, "never ends"},
  };
  for (const BadLine& c : cases) {
    const Parsed p = parse(std::string(kHeader) + c.text);
    EXPECT_EQ(p.status, Status::kConfig) << c.text;
    EXPECT_EQ(p.error.line, c.line) << c.text << " -> " << p.error.message.data();
    EXPECT_NE(std::string(p.error.message.data()).find(c.expect), std::string::npos)
        << c.text << " -> '" << p.error.message.data() << "' lacks '" << c.expect << "'";
    EXPECT_EQ(p.tables->message_count, 0U) << "failed tables must be empty";
  }
}

TEST(DbcParse, TooManyMessagesIsAConfigurationError) {
  std::string text;
  for (std::size_t i = 0; i <= kMaxDbcMessages; ++i) {
    text += "BO_ " + std::to_string(i) + " M" + std::to_string(i) + ": 1 ECU\n";
  }
  const Parsed p = parse(text);
  EXPECT_EQ(p.status, Status::kConfig);
  EXPECT_EQ(p.error.line, static_cast<int>(kMaxDbcMessages) + 1);
}

TEST(DbcParse, MissingFileIsAConfigurationError) {
  auto tables = std::make_unique<DbcTables>();
  DbcParseError err;
  EXPECT_EQ(load_dbc("/nonexistent/rover.dbc", *tables, err), Status::kConfig);
  EXPECT_NE(std::string(err.message.data()).find("/nonexistent/rover.dbc"), std::string::npos);
}

TEST(DbcParse, RoverDbcLoadsWithEveryMessageProtected) {
  auto tables = std::make_unique<DbcTables>();
  DbcParseError err;
  const std::string path = (test::source_dir() / "config/rover.dbc").string();
  ASSERT_EQ(load_dbc(path.c_str(), *tables, err), Status::kOk) << path << ":" << err.line << ": " << err.message.data();
  EXPECT_GE(tables->message_count, 5U);
  for (const char* name : {"GYRO_RATES", "ACCELERATION", "WHEEL_ENCODERS", "BODY_VELOCITY", "ACKERMANN"}) {
    const MessageDef* m = tables->find(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_GE(tables->find_signal(*m, "COUNTER"), 0) << name;
    EXPECT_GE(tables->find_signal(*m, "CHECKSUM"), 0) << name;
  }
}

TEST(DbcParse, HondaCivicDbcFitsTheCapacities) {
  CAIRN_REQUIRE_SHARED_DATA(path, "can-real/honda_civic_hatchback_ex_2017_can_generated.dbc");
  auto tables = std::make_unique<DbcTables>();
  DbcParseError err;
  ASSERT_EQ(load_dbc(path.c_str(), *tables, err), Status::kOk) << err.line << ": " << err.message.data();
  // shared/data/README.md: the DBC behind the real-log cross-check.
  EXPECT_EQ(tables->message_count, 50U);
  EXPECT_EQ(tables->signal_count, 410U);
  // LKAS_HUD_A/B (13274, 13275) are 11-bit ids above 0x7FF in opendbc's file.
  EXPECT_EQ(tables->nonconforming_ids, 2U);
  const MessageDef* wheels = tables->find(0x1D0, false);
  ASSERT_NE(wheels, nullptr);
  EXPECT_EQ(wheels->name.view(), "WHEEL_SPEEDS");
}

}  // namespace
}  // namespace cairn::odometry
