// Every real DBC of shared/data/dbc-corpus read by cairn and by canmatrix (the oracle, run by /usr/bin/python3
// through dbc_corpus_reference.py beside this file): the parses must agree field by field, and frames that
// canmatrix encodes from random values of every signal must decode to canmatrix's values through cairn-can.
// The folder also holds opendbc's licence (opendbc_LICENSE_MIT.txt), which is no DBC.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "cairn/odometry/dbc.hpp"
#include "cairn/test/run_command.hpp"
#include "cairn/test/shared_data.hpp"

namespace cairn {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using odometry::DbcTables;
using odometry::MessageDef;
using odometry::SignalDef;

constexpr const char* kPython = "/usr/bin/python3";
constexpr int kExitModuleMissing = 77;
constexpr int kSeed = 22;

struct Corpus {
  std::vector<fs::path> dbcs;
  fs::path oracle_dir;
  int oracle_exit = -1;
  ~Corpus() {
    std::error_code ignored;
    if (!oracle_dir.empty()) fs::remove_all(oracle_dir, ignored);
  }
};

// The oracle runs once for the whole corpus (one interpreter: its start-up dominates).
const Corpus& corpus(const fs::path& dir) {
  static const Corpus c = [&] {
    Corpus k;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().extension() == ".dbc") k.dbcs.push_back(e.path());
    }
    std::sort(k.dbcs.begin(), k.dbcs.end());
    k.oracle_dir = fs::temp_directory_path() / ("cairn_dbc_corpus_" + std::to_string(::getpid()));
    fs::create_directories(k.oracle_dir);
    std::string cmd = std::string(kPython) + " '" +
                      (test::source_dir() / "tests/integration/dbc_corpus/dbc_corpus_reference.py").string() + "' '" +
                      k.oracle_dir.string() + "' " + std::to_string(kSeed);
    for (const fs::path& p : k.dbcs) cmd += " '" + p.string() + "'";
    k.oracle_exit = test::run_command(cmd + " >/dev/null 2>&1").exit_code;
    return k;
  }();
  return c;
}

#define CAIRN_REQUIRE_ORACLE(var)                                                                   \
  CAIRN_REQUIRE_SHARED_DATA(var##_dir, "dbc-corpus");                                                \
  if (!fs::exists(kPython)) GTEST_SKIP() << kPython << " absent: the canmatrix oracle cannot run";   \
  const Corpus& var = corpus(var##_dir);                                                             \
  if (var.oracle_exit == kExitModuleMissing) GTEST_SKIP() << "canmatrix missing for " << kPython;    \
  ASSERT_EQ(var.oracle_exit, 0) << "dbc_corpus_reference.py failed"

json oracle(const Corpus& c, const fs::path& dbc) {
  std::ifstream in(c.oracle_dir / (dbc.stem().string() + ".json"));
  return json::parse(in);
}

std::unique_ptr<DbcTables> load_whole(const fs::path& dbc, std::vector<odometry::DbcWarning>* warnings, std::string& why) {
  auto tables = std::make_unique<DbcTables>();
  odometry::DbcParseError err;
  odometry::DbcParseOptions options;
  options.sizing = odometry::DbcSizing::kWholeFile;
  options.warnings = warnings;
  if (odometry::load_dbc(dbc.c_str(), *tables, err, options) != Status::kOk) {
    why = std::to_string(err.line) + ": " + err.message.data();
    return nullptr;
  }
  return tables;
}

double number(const json& text) { return std::strtod(text.get<std::string>().c_str(), nullptr); }

// The oracle's texts are canmatrix's, decoded as ISO-8859-1; JSON carries them as UTF-8. Back to the file's bytes.
std::string file_bytes(const json& text) {
  const std::string utf8 = text.get<std::string>();
  std::string out;
  for (std::size_t i = 0; i < utf8.size(); ++i) {
    const auto c = static_cast<unsigned char>(utf8[i]);
    if (c >= 0xC0 && i + 1 < utf8.size()) {
      out += static_cast<char>(((c & 0x1FU) << 6) | (static_cast<unsigned char>(utf8[++i]) & 0x3FU));
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

const char* mux_name(odometry::MuxRole r) {
  switch (r) {
    case odometry::MuxRole::kPlain: return "plain";
    case odometry::MuxRole::kSwitch: return "switch";
    case odometry::MuxRole::kMultiplexed: return "multiplexed";
    case odometry::MuxRole::kMultiplexedSwitch: return "multiplexed_switch";
  }
  return "?";
}

// Field-by-field comparison of one signal; returns the differences, empty when none. `values_ignored`: canmatrix
// dropped the signal's VAL_ line for its missing ';', which cairn reads up to the next statement.
std::string compare_signal(const DbcTables& t, const SignalDef& s, const json& ref, bool values_ignored) {
  std::ostringstream d;
  auto differ = [&](const char* field, const auto& ours, const auto& theirs) {
    if (!(ours == theirs)) d << " " << field << " " << ours << " vs " << theirs << ";";
  };
  differ("start_bit", static_cast<int>(s.start_bit), ref["start_bit"].get<int>());
  differ("length", static_cast<int>(s.length), ref["length"].get<int>());
  differ("little_endian", s.order == odometry::ByteOrder::kIntel, ref["little_endian"].get<bool>());
  differ("signed", s.type == odometry::ValueType::kSigned, ref["signed"].get<bool>() && !ref["float"].get<bool>());
  differ("float", s.type == odometry::ValueType::kFloat32 || s.type == odometry::ValueType::kFloat64, ref["float"].get<bool>());
  differ("factor", s.factor, number(ref["factor"]));
  differ("offset", s.offset, number(ref["offset"]));
  differ("min", s.minimum, number(ref["min"]));
  differ("max", s.maximum, number(ref["max"]));
  differ("unit", std::string(s.unit.view()), file_bytes(ref["unit"]).substr(0, odometry::kMaxDbcUnitLength));
  differ("decodable", s.decodable, ref["fits"].get<bool>());
  differ("mux", std::string(mux_name(s.mux)), ref["mux"].get<std::string>());
  if (!ref["mux_value"].is_null() && ref["mux_ranges"].empty()) {
    differ("mux_value", s.mux_value, ref["mux_value"].get<std::uint64_t>());
  }
  if (!ref["mux_switch"].is_null() && s.mux_switch >= 0) {
    differ("mux_switch", std::string(t.signals[static_cast<std::size_t>(s.mux_switch)].name.view()),
           ref["mux_switch"].get<std::string>());
  }
  std::vector<std::vector<std::uint64_t>> ranges;
  for (const odometry::MuxRange& r : t.mux_ranges_of(s)) ranges.push_back({r.low, r.high});
  if (ranges != ref["mux_ranges"].get<std::vector<std::vector<std::uint64_t>>>()) d << " mux_ranges differ;";
  std::map<std::string, std::string> values, ref_values;
  for (const odometry::ValueDescription& v : t.values_of(s)) values[std::to_string(v.value)] = std::string(t.text_of(v));
  for (const auto& [k, v] : ref["values"].items()) ref_values[k] = file_bytes(v);
  if (values_ignored) {
    if (values.empty() || !ref_values.empty()) d << " expected a value table canmatrix ignored;";
  } else if (values != ref_values) {
    d << " value table differs (" << values.size() << " vs " << ref["values"].size() << " entries);";
  }
  return d.str();
}

TEST(DbcCorpus, EveryFileParsesExactlyAsCanmatrixReadsIt) {
  CAIRN_REQUIRE_ORACLE(c);
  ASSERT_EQ(c.dbcs.size(), 57U) << "the corpus of the README: 57 DBC files";
  std::size_t parsed = 0, messages = 0, signals = 0, value_tables = 0, warnings_total = 0, mismatches = 0;
  std::size_t known_differences = 0;  // where canmatrix refuses or ignores a line that cairn reads
  for (const fs::path& dbc : c.dbcs) {
    std::vector<odometry::DbcWarning> warnings;
    std::string why;
    const auto tables = load_whole(dbc, &warnings, why);
    if (!tables) {
      ADD_FAILURE() << dbc.filename() << ":" << why;
      continue;
    }
    ++parsed;
    warnings_total += warnings.size();
    const json ref = oracle(c, dbc);
    const auto refused_messages = ref["canmatrix_refused_messages"].get<std::set<std::string>>();
    const auto refused_signals = ref["canmatrix_refused_signals"].get<std::set<std::string>>();
    std::set<std::pair<std::uint32_t, std::string>> unterminated_values;
    for (const json& u : ref["canmatrix_unterminated_values"]) unterminated_values.emplace(u[0].get<std::uint32_t>(), u[1].get<std::string>());
    auto mismatch = [&](const std::string& what) {
      if (++mismatches <= 20) ADD_FAILURE() << dbc.filename() << ": " << what;
    };
    EXPECT_EQ(tables->message_count, ref["messages"].size() + refused_messages.size()) << dbc.filename();
    EXPECT_EQ(tables->skipped_messages, ref["independent_signal_messages"].get<std::size_t>()) << dbc.filename();
    known_differences += refused_messages.size() + refused_signals.size() + unterminated_values.size();
    for (const std::string& name : refused_messages) {
      const MessageDef* m = tables->find(name);
      if (m == nullptr || m->extended || m->id <= 0x7FF) mismatch(name + ": canmatrix refuses its id, cairn must keep it as nonconforming");
    }
    for (const json& rm : ref["messages"]) {
      const std::string name = rm["name"].get<std::string>();
      const MessageDef* m = tables->find(rm["id"].get<std::uint32_t>(), rm["extended"].get<bool>());
      if (m == nullptr || m->name.view() != name) {
        mismatch("message " + name + " (id " + std::to_string(rm["id"].get<std::uint32_t>()) + ") missing or misnamed");
        continue;
      }
      ++messages;
      if (m->length != rm["length"].get<int>()) mismatch(name + ": length differs");
      if (m->cycle_time_ms != rm["cycle_time"].get<std::uint32_t>()) mismatch(name + ": cycle time differs");
      std::size_t compared = 0;
      for (const json& rs : rm["signals"]) {
        const int index = tables->find_signal(*m, rs["name"].get<std::string>());
        if (index < 0) {
          mismatch(name + "." + rs["name"].get<std::string>() + " missing");
          continue;
        }
        const SignalDef& s = tables->signals[static_cast<std::size_t>(index)];
        const std::uint32_t dbc_id = m->id | (m->extended ? 0x80000000U : 0U);
        const std::string diff = compare_signal(*tables, s, rs, unterminated_values.count({dbc_id, std::string(s.name.view())}) > 0);
        if (!diff.empty()) mismatch(name + "." + std::string(s.name.view()) + ":" + diff);
        ++compared;
        value_tables += s.value_count > 0 ? 1 : 0;
      }
      for (const SignalDef& s : tables->signals_of(*m)) {  // cairn may only hold more where canmatrix refused a line
        if (refused_signals.count(std::string(s.name.view())) == 0 &&
            std::none_of(rm["signals"].begin(), rm["signals"].end(), [&](const json& r) { return r["name"] == s.name.view(); })) {
          mismatch(name + "." + std::string(s.name.view()) + ": cairn has it, canmatrix does not");
        }
      }
      signals += compared;
    }
  }
  EXPECT_EQ(parsed, c.dbcs.size());
  EXPECT_EQ(mismatches, 0U);
  std::printf("[   INFO   ] %zu of %zu DBC files parsed; %zu messages and %zu signals (%zu with value tables) equal "
              "canmatrix's, %zu warnings, %zu lines canmatrix refuses or ignores and cairn reads, %zu mismatches\n",
              parsed, c.dbcs.size(), messages, signals, value_tables, warnings_total, known_differences, mismatches);
  RecordProperty("signals_compared", static_cast<int>(signals));
}

// One cairn-can decode --json line per decoded frame, in log order.
std::vector<json> cairn_can_decode(const fs::path& dbc, const fs::path& log) {
  const std::string cmd = std::string("'") + CAIRN_CAN_TOOL + "' decode --json --dbc '" + dbc.string() + "' '" +
                          log.string() + "' 2>/dev/null";
  const test::CommandResult r = test::run_command(cmd);
  std::vector<json> out;
  std::istringstream text(r.output);
  for (std::string line; std::getline(text, line);) out.push_back(json::parse(line));
  return out;
}

TEST(DbcCorpus, FramesCanmatrixEncodesDecodeThroughCairnCanToCanmatrixValues) {
  CAIRN_REQUIRE_ORACLE(c);
  std::size_t frames = 0, values = 0, exact = 0, mismatches = 0, skipped_messages = 0;
  double worst_in_resolutions = 0.0;
  for (const fs::path& dbc : c.dbcs) {
    std::vector<odometry::DbcWarning> warnings;
    std::string why;
    const auto tables = load_whole(dbc, &warnings, why);
    ASSERT_TRUE(tables) << dbc << ":" << why;
    const json ref = oracle(c, dbc);
    const auto refused_signals = ref["canmatrix_refused_signals"].get<std::set<std::string>>();
    const std::vector<json> ours = cairn_can_decode(dbc, c.oracle_dir / (dbc.stem().string() + ".log"));
    std::map<int, const json*> by_index;  // cairn-can's lines carry the frame's time: index / 1000 s
    for (const json& line : ours) by_index[static_cast<int>(std::lround(line["t"].get<double>() * 1000.0))] = &line;
    auto mismatch = [&](const std::string& what) {
      if (++mismatches <= 20) ADD_FAILURE() << dbc.filename() << ": " << what;
    };
    for (const json& rm : ref["messages"]) {
      const MessageDef* m = tables->find(rm["name"].get<std::string>());
      // A message holding a signal canmatrix refused decodes differently by construction (vw_pq's MO2_Mp_Code).
      const bool comparable = m != nullptr && std::none_of(tables->signals_of(*m).begin(), tables->signals_of(*m).end(),
                                                           [&](const SignalDef& s) { return refused_signals.count(std::string(s.name.view())) > 0; });
      if (!comparable) {
        skipped_messages += 1;
        continue;
      }
      for (const json& rf : rm["frames"]) {
        ++frames;
        const auto it = by_index.find(rf["index"].get<int>());
        if (it == by_index.end()) {
          mismatch(rm["name"].get<std::string>() + " frame " + rf["data"].get<std::string>() + ": cairn-can decoded nothing");
          continue;
        }
        const json& got = it->second->at("signals");
        if (got.size() != rf["signals"].size()) {
          mismatch(rm["name"].get<std::string>() + " " + rf["data"].get<std::string>() + ": " + std::to_string(got.size()) +
                   " signals vs canmatrix's " + std::to_string(rf["signals"].size()));
        }
        for (const auto& [name, expected] : rf["signals"].items()) {
          const int index = tables->find_signal(*m, name);
          if (!got.contains(name) || index < 0) {
            mismatch(rm["name"].get<std::string>() + "." + name + " not decoded by cairn-can");
            continue;
          }
          ++values;
          const SignalDef& s = tables->signals[static_cast<std::size_t>(index)];
          const double want = number(expected[1]);
          const double have = got[name].get<double>();
          const double diff = std::fabs(have - want);
          // The signal's resolution is its factor; a physical value beyond 2^53 steps is what a double holds.
          const double resolution = s.factor != 0.0 ? std::fabs(s.factor) : 1.0;
          const double tolerance = std::max(resolution * 1e-6, 4.0 * std::ldexp(std::fabs(want), -52));
          exact += diff == 0.0 ? 1 : 0;
          worst_in_resolutions = std::max(worst_in_resolutions, diff / resolution);
          if (!(diff <= tolerance)) {
            char text[200];
            std::snprintf(text, sizeof text, "%s.%s (raw %s): cairn %.17g vs canmatrix %s", rm["name"].get<std::string>().c_str(),
                          name.c_str(), expected[0].get<std::string>().c_str(), have, expected[1].get<std::string>().c_str());
            mismatch(text);
          }
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0U);
  EXPECT_GT(values, 20000U);
  std::printf("[   INFO   ] %zu frames, %zu signal values compared (%zu exact), worst difference %.3g of a resolution "
              "step, %zu messages not comparable (a signal canmatrix refused), %zu mismatches\n",
              frames, values, exact, worst_in_resolutions, skipped_messages, mismatches);
  RecordProperty("values_compared", static_cast<int>(values));
}

}  // namespace
}  // namespace cairn
