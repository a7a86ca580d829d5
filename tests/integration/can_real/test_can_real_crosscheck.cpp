// Real CAN captures read and decoded by cairn, compared with independent readers (python-can, canmatrix) run by
// /usr/bin/python3 through the committed scripts beside this file (ODO-07, CDP-04): the decoder agrees with
// canmatrix, and the replay parser reads every line of every log exactly as python3-can's candump reader does.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "cairn/candump/candump.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/frame_validator.hpp"
#include "cairn/test/run_command.hpp"
#include "cairn/test/shared_data.hpp"

namespace cairn {
namespace {

namespace fs = std::filesystem;
using odometry::DbcTables;

constexpr const char* kPython = "/usr/bin/python3";
constexpr int kExitModuleMissing = 77;
constexpr double kRelativeTolerance = 1e-9;

struct CommandOutput {
  int exit_code = -1;
  std::vector<std::string> lines;
};

CommandOutput run_script(const std::string& script, const std::vector<fs::path>& args) {
  std::string cmd = std::string(kPython) + " '" + (test::source_dir() / "tests/integration/can_real" / script).string() + "'";
  for (const fs::path& a : args) cmd += " '" + a.string() + "'";
  cmd += " 2>/dev/null";
  const test::CommandResult r = test::run_command(cmd);
  CommandOutput out;
  out.exit_code = r.exit_code;
  std::istringstream text(r.output);
  for (std::string line; std::getline(text, line);) out.lines.push_back(line);
  return out;
}

#define CAIRN_REQUIRE_PYTHON()                                                                     \
  if (!fs::exists(kPython)) GTEST_SKIP() << kPython << " absent: the python oracle cannot run"

// Every frame of a candump log as read by our parser; malformed lines are counted.
struct ReadLog {
  std::vector<hal::CanFrame> frames;
  std::vector<bool> transmitted;
  std::size_t malformed = 0;
};

ReadLog read_log(const fs::path& path) {
  ReadLog log;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    hal::CanFrame frame{};
    candump::IfaceName iface;
    const Status s = candump::parse_line(line, frame, iface);
    if (s == Status::kOk) {
      log.frames.push_back(frame);
    } else if (s == Status::kInvalidInput) {
      ++log.malformed;
    }
  }
  return log;
}

// The canonical line of candump_reference.py for one of our frames.
std::string canonical(std::size_t index, const hal::CanFrame& f) {
  namespace flags = hal::can_flags;
  std::string fl;
  if (f.extended()) fl += 'X';
  if (f.remote()) fl += 'R';
  if (f.error()) fl += 'E';
  if (f.fd()) fl += 'F';
  if ((f.flags & flags::kBrs) != 0) fl += 'B';
  if ((f.flags & flags::kEsi) != 0) fl += 'I';
  if ((f.flags & flags::kTransmitted) != 0) fl += 'T';
  if (fl.empty()) fl = "-";
  std::string data;
  char hex[4];
  if (!f.remote()) {
    for (std::size_t i = 0; i < f.len; ++i) {
      std::snprintf(hex, sizeof hex, "%02X", f.data[i]);
      data += hex;
    }
  }
  if (data.empty()) data = "-";
  // Microseconds, rounded as the script rounds python-can's float seconds.
  const long long us = (f.time.ns + 500) / 1000;
  char head[96];
  std::snprintf(head, sizeof head, "%zu %lld %X %s %u ", index, us, f.id, fl.c_str(), static_cast<unsigned>(f.len));
  return head + data;
}

TEST(CanRealCrossCheck, CandumpParserReadsEveryLogExactlyAsPythonCan) {
  CAIRN_REQUIRE_SHARED_DATA(dir, "can-real");
  CAIRN_REQUIRE_PYTHON();
  std::vector<fs::path> logs;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".log") logs.push_back(e.path());
  }
  std::sort(logs.begin(), logs.end());
  ASSERT_FALSE(logs.empty());
  // One interpreter for every log: its start-up dominates the run time.
  const CommandOutput ref = run_script("candump_reference.py", logs);
  if (ref.exit_code == kExitModuleMissing) GTEST_SKIP() << "python-can missing for " << kPython;
  ASSERT_EQ(ref.exit_code, 0) << "candump_reference.py failed";
  std::map<std::string, std::vector<std::string>> ref_lines;
  std::vector<std::string>* current = nullptr;
  for (const std::string& line : ref.lines) {
    if (line.rfind("## ", 0) == 0) {
      current = &ref_lines[line.substr(3)];
    } else if (current != nullptr) {
      current->push_back(line);
    }
  }
  std::size_t total = 0;
  for (const fs::path& log_path : logs) {
    const std::vector<std::string>& expected = ref_lines[log_path.string()];
    const ReadLog ours = read_log(log_path);
    EXPECT_EQ(ours.malformed, 0U) << log_path;
    ASSERT_EQ(ours.frames.size(), expected.size()) << log_path;
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < ours.frames.size(); ++i) {
      const std::string mine = canonical(i, ours.frames[i]);
      if (mine != expected[i] && ++mismatches <= 5) {
        ADD_FAILURE() << log_path.filename() << " frame " << i << ": cairn '" << mine << "' python-can '" << expected[i] << "'";
      }
    }
    EXPECT_EQ(mismatches, 0U) << log_path;
    std::printf("[   INFO   ] %s: %zu frames, %zu mismatches\n", log_path.filename().c_str(), ours.frames.size(), mismatches);
    total += ours.frames.size();
  }
  RecordProperty("frames_compared", static_cast<int>(total));
}

struct RefSignal {
  std::uint64_t raw = 0;
  std::string physical;
};

// Decodes the log with our tables and compares every signal with dbc_reference.py (canmatrix + python-can).
void expect_decode_matches_canmatrix(const fs::path& dbc_path, const fs::path& log_path, std::size_t min_decoded) {
  auto tables = std::make_unique<DbcTables>();
  odometry::DbcParseError err;
  ASSERT_EQ(odometry::load_dbc(dbc_path.c_str(), *tables, err), Status::kOk)
      << dbc_path << ":" << err.line << ": " << err.message.data();
  const CommandOutput ref = run_script("dbc_reference.py", {dbc_path, log_path});
  if (ref.exit_code == kExitModuleMissing) GTEST_SKIP() << "canmatrix or python-can missing for " << kPython;
  ASSERT_EQ(ref.exit_code, 0) << "dbc_reference.py failed on " << dbc_path;
  ASSERT_FALSE(ref.lines.empty());

  std::map<std::size_t, std::string> ref_by_frame;
  std::size_t ref_unknown = 0;
  for (const std::string& line : ref.lines) {
    if (line.rfind("# unknown ", 0) == 0) {
      ref_unknown = std::stoul(line.substr(10));
      continue;
    }
    ref_by_frame[std::stoul(line.substr(0, line.find(' ')))] = line;
  }

  const ReadLog log = read_log(log_path);
  ASSERT_EQ(log.malformed, 0U);
  std::array<odometry::DecodedSignal, odometry::kMaxSignalsPerMessage> out{};
  std::size_t decoded_frames = 0;
  std::size_t unknown = 0;
  std::size_t values = 0;
  std::size_t scaled_values = 0;
  std::size_t mismatches = 0;
  double worst_relative = 0.0;
  auto mismatch = [&](std::size_t i, const std::string& what) {
    if (++mismatches <= 10) ADD_FAILURE() << log_path.filename() << " frame " << i << ": " << what;
  };
  for (std::size_t i = 0; i < log.frames.size(); ++i) {
    std::size_t count = 0;
    const odometry::MessageDef* msg = nullptr;
    const Status s = odometry::decode_frame(*tables, log.frames[i], out, count, &msg);
    const auto it = ref_by_frame.find(i);
    if (s == Status::kNotFound) {
      ++unknown;
      if (it != ref_by_frame.end()) mismatch(i, "cairn does not know the id, canmatrix decoded: " + it->second);
      continue;
    }
    if (it == ref_by_frame.end()) {
      mismatch(i, std::string("cairn decoded ") + msg->name.c_str() + ", canmatrix has no such message");
      continue;
    }
    std::istringstream fields(it->second);
    std::string index_text, id_text, name;
    fields >> index_text >> id_text >> name;
    if (name != msg->name.view()) mismatch(i, "message name " + std::string(msg->name.view()) + " vs " + name);
    std::map<std::string, RefSignal> ref_signals;
    std::string token;
    bool ref_refused = false;
    while (fields >> token) {
      if (token[0] == '!') {
        ref_refused = true;
        continue;
      }
      const std::size_t eq = token.find('=');
      const std::size_t colon = token.find(':', eq);
      ref_signals[token.substr(0, eq)] = RefSignal{std::stoull(token.substr(eq + 1, colon - eq - 1)), token.substr(colon + 1)};
    }
    if (s != Status::kOk || ref_refused) {
      if ((s != Status::kOk) != ref_refused) mismatch(i, std::string("cairn: ") + to_string(s) + ", canmatrix: " + it->second);
      continue;
    }
    ++decoded_frames;
    if (count != ref_signals.size()) mismatch(i, "signal count " + std::to_string(count) + " vs " + std::to_string(ref_signals.size()));
    for (std::size_t k = 0; k < count; ++k) {
      const odometry::SignalDef& sig = tables->signals[out[k].signal];
      const auto r = ref_signals.find(std::string(sig.name.view()));
      if (r == ref_signals.end()) {
        mismatch(i, std::string("signal ") + sig.name.c_str() + " not decoded by canmatrix");
        continue;
      }
      ++values;
      if (r->second.raw != out[k].raw) {
        mismatch(i, std::string(sig.name.c_str()) + " raw " + std::to_string(out[k].raw) + " vs " + std::to_string(r->second.raw));
      }
      const double expected = std::strtod(r->second.physical.c_str(), nullptr);
      const bool scaled = sig.factor != 1.0 || sig.offset != 0.0;
      scaled_values += scaled ? 1 : 0;
      if (!scaled) {
        if (out[k].value != expected) mismatch(i, std::string(sig.name.c_str()) + " value " + std::to_string(out[k].value) + " vs " + r->second.physical);
        continue;
      }
      const double diff = std::fabs(out[k].value - expected);
      const double rel = expected == 0.0 ? diff : diff / std::fabs(expected);
      worst_relative = std::max(worst_relative, rel);
      if (rel > kRelativeTolerance) {
        char msg_text[160];
        std::snprintf(msg_text, sizeof msg_text, "%s value %.17g vs %s (relative %.3g)", sig.name.c_str(), out[k].value,
                      r->second.physical.c_str(), rel);
        mismatch(i, msg_text);
      }
    }
  }
  EXPECT_EQ(unknown, ref_unknown);
  EXPECT_EQ(mismatches, 0U);
  EXPECT_GE(decoded_frames, min_decoded);
  std::printf("[   INFO   ] %s with %s: %zu frames, %zu decoded, %zu unknown id, %zu signal values compared "
              "(%zu scaled), worst relative error %.3g, %zu mismatches\n",
              log_path.filename().c_str(), dbc_path.filename().c_str(), log.frames.size(), decoded_frames, unknown,
              values, scaled_values, worst_relative, mismatches);
}

TEST(CanRealCrossCheck, CivicTypeRDriveDecodesExactlyAsCanmatrix) {
  CAIRN_REQUIRE_SHARED_DATA(log_path, "can-real/civic_19_type_r-turnonanddrive.log");
  CAIRN_REQUIRE_SHARED_DATA(dbc_path, "can-real/honda_civic_hatchback_ex_2017_can_generated.dbc");
  CAIRN_REQUIRE_PYTHON();
  // The README says 28,835 frames; WHEEL_SPEEDS alone is sent at 50 Hz for 65 s.
  expect_decode_matches_canmatrix(dbc_path, log_path, 10000);
}

TEST(CanRealCrossCheck, YarisSteeringDecodesExactlyAsCanmatrix) {
  CAIRN_REQUIRE_SHARED_DATA(log_path, "can-real/Yaris_09-steering.log");
  CAIRN_REQUIRE_SHARED_DATA(dbc_path, "can-real/Yaris_09-toyota_iQ_2009_can.dbc");
  CAIRN_REQUIRE_PYTHON();
  expect_decode_matches_canmatrix(dbc_path, log_path, 100);
}

// rover.dbc frames built by our encoder with random raw values in every signal, then sealed: canmatrix must
// decode the same values (this covers Intel and signed signals, which the Honda file hardly uses) and an
// independent Python CRC must accept every checksum (docs/can-icd.md, "Integrity").
TEST(CanRealCrossCheck, RoverFramesDecodeAsCanmatrixAndCarryValidChecksums) {
  CAIRN_REQUIRE_PYTHON();
  const fs::path dbc = test::source_dir() / "config/rover.dbc";
  auto tables = std::make_unique<DbcTables>();
  odometry::DbcParseError err;
  ASSERT_EQ(odometry::load_dbc(dbc.c_str(), *tables, err), Status::kOk) << err.line << ": " << err.message.data();
  odometry::FrameValidator sealer;
  ASSERT_EQ(sealer.init(*tables), Status::kOk);
  const fs::path log = fs::temp_directory_path() / ("cairn_rover_crosscheck_" + std::to_string(::getpid()) + ".log");
  {
    std::ofstream out(log);
    std::mt19937_64 rng(5);
    for (int i = 0; i < 500; ++i) {
      const odometry::MessageDef& m = tables->messages[static_cast<std::size_t>(i) % tables->message_count];
      hal::CanFrame f{};
      f.time = Timestamp::from_ns(1'000'000'000LL + i * 1'000'000LL);
      ASSERT_EQ(odometry::encode_frame(*tables, m, {}, f), Status::kOk);
      for (const odometry::SignalDef& sig : tables->signals_of(m)) {
        odometry::insert_raw(sig, rng(), std::span<std::uint8_t>(f.data.data(), f.len));
      }
      ASSERT_EQ(sealer.seal(f, static_cast<std::uint8_t>(i / tables->message_count)), Status::kOk);
      char buf[candump::kMaxLineLength];
      out << std::string(buf, candump::format_line(f, "can0", buf, sizeof buf)) << "\n";
    }
  }
  const CommandOutput crc = run_script("rover_crc_reference.py", {log});
  if (crc.exit_code == kExitModuleMissing) GTEST_SKIP() << "python-can missing for " << kPython;
  ASSERT_EQ(crc.exit_code, 0);
  ASSERT_FALSE(crc.lines.empty());
  EXPECT_EQ(crc.lines[0], "500 0") << "frames and checksum mismatches per the Python CRC";
  expect_decode_matches_canmatrix(dbc, log, 500);
  fs::remove(log);
}

}  // namespace
}  // namespace cairn
