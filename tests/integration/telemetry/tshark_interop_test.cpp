// Interop with a real ground tool: Wireshark's CCSDS dissector, run as tshark on a pcap we
// write, must read the APID, sequence count and packet data length we put in (requirement TLM-10).
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cairn/telemetry/encoder.hpp"
#include "cairn/telemetry/space_packet.hpp"
#include "cairn/test/run_command.hpp"
#include "pcap_writer.hpp"

namespace cairn::telemetry {
namespace {

constexpr std::uint16_t kPort = 47001;
#if defined(CAIRN_TEST_UNDER_EMULATOR)
constexpr bool kUnderEmulator = true;
#else
constexpr bool kUnderEmulator = false;
#endif
#define CAIRN_SKIP_IF_EMULATED() \
  if (kUnderEmulator) GTEST_SKIP() << "fork() hangs under qemu-user on this machine; this test runs on the host build"


std::string find_tshark() {
  for (const char* p : {"/usr/bin/tshark", "/usr/local/bin/tshark"}) {
    if (access(p, X_OK) == 0) return p;
  }
  return {};
}

struct Expected {
  std::uint16_t apid;
  std::uint16_t sequence;
  std::uint16_t data_length;
};

TEST(TsharkInterop, DissectsOurPacketsAsCcsdsWithOurApidSequenceCountAndLength) {
  CAIRN_SKIP_IF_EMULATED();
  const std::string tshark = find_tshark();
  if (tshark.empty()) GTEST_SKIP() << "tshark not installed (apt-get install tshark): CCSDS interop not checked";

  PacketEncoder encoder;
  encoder.set_next_sequence(Apid::kPose, 16379);  // crosses the 14-bit wrap
  test::PcapWriter pcap(40000, kPort);
  std::vector<Expected> expected;
  std::array<std::uint8_t, kMaxPacketSize> buffer{};
  const auto add = [&](std::size_t size, std::int64_t t) {
    PrimaryHeader h;
    ASSERT_EQ(decode_primary_header(buffer, h), Status::kOk);
    expected.push_back({h.apid, h.sequence_count, h.data_length});
    pcap.add(std::span(buffer).first(size), t);
  };
  for (int i = 0; i < 12; ++i) {
    PoseTelemetry pose;
    pose.time = Timestamp::from_ns(1'000'000'000LL + i * 20'000'000LL);
    pose.position = {0.1 * i, 0.0, 0.0};
    const auto n = encoder.encode(pose, buffer);
    ASSERT_TRUE(n.ok());
    add(n.value(), pose.time.ns);
    if (i % 5 == 4) {
      HealthTelemetry health;
      health.time = pose.time;
      const auto m = encoder.encode(health, buffer);
      ASSERT_TRUE(m.ok());
      add(m.value(), pose.time.ns);
      Event event;
      event.time = pose.time;
      event.arg_count = 2;
      const auto k = encoder.encode(event, buffer);
      ASSERT_TRUE(k.ok());
      add(k.value(), pose.time.ns);
    }
  }
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string file = (dir / ("cairn_tshark_" + std::to_string(getpid()) + ".pcap")).string();
  const std::string errors = file + ".stderr";
  ASSERT_TRUE(pcap.write(file));

  const std::string command = tshark + " -n -r " + file + " -d udp.port==" + std::to_string(kPort) +
                              ",ccsds -T fields -E separator=, -e ccsds.version -e ccsds.type"
                              " -e ccsds.secheader -e ccsds.apid -e ccsds.seqnum -e ccsds.length 2>" + errors;
  const cairn::test::CommandResult tshark_run = cairn::test::run_command(command);
  const int code = tshark_run.exit_code;
  const std::string& out = tshark_run.output;
  std::ifstream err_stream(errors);
  const std::string tshark_stderr((std::istreambuf_iterator<char>(err_stream)), std::istreambuf_iterator<char>());
  std::filesystem::remove(file);
  std::filesystem::remove(errors);
  ASSERT_EQ(code, 0) << "tshark failed: " << tshark_stderr;

  std::istringstream lines(out);
  std::string line;
  std::size_t i = 0;
  while (std::getline(lines, line)) {
    ASSERT_LT(i, expected.size()) << "extra line from tshark: " << line;
    unsigned version = 9, type = 9, apid = 0, seq = 0, length = 0;
    char secheader[8] = {};
    ASSERT_EQ(std::sscanf(line.c_str(), "%u,%u,%7[^,],%u,%u,%u", &version, &type, secheader, &apid, &seq, &length), 6)
        << "tshark line " << i << ": '" << line << "'";
    EXPECT_EQ(version, 0u);
    EXPECT_EQ(type, 0u) << "telemetry";
    EXPECT_TRUE(std::string(secheader) == "1" || std::string(secheader) == "True") << secheader;
    EXPECT_EQ(apid, expected[i].apid) << "packet " << i;
    EXPECT_EQ(seq, expected[i].sequence) << "packet " << i;
    EXPECT_EQ(length, expected[i].data_length) << "packet " << i;
    ++i;
  }
  EXPECT_EQ(i, expected.size()) << "tshark printed fewer packets than we wrote; stderr: " << tshark_stderr;
  // The wrap really happened in what tshark read.
  bool wrapped = false;
  for (std::size_t k = 1; k < expected.size(); ++k) {
    wrapped = wrapped || (expected[k].apid == 0x101 && expected[k].sequence == 0);
  }
  EXPECT_TRUE(wrapped);
}

}  // namespace
}  // namespace cairn::telemetry
